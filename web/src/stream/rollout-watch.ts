// The rollout event stream: WebSocket /v1/rollouts:watch?id=0&access_token=<token> on the page's
// origin, one JSON RolloutEvent per text frame (every rollout). While it is not open the owner polls
// (the Firmware page: GET /v1/rollouts every second); it reconnects with backoff (backoffMs) until
// stop(). Main thread only; callbacks run on it.
import { parseRolloutEvent, type RolloutEvent } from '../api/firmware';
import { backoffMs } from './batch';

export interface RolloutWatchCallbacks {
  onEvent(e: RolloutEvent): void;
  /** open: events flow; closed: not connected (poll), detail says why. */
  onState(open: boolean, detail: string): void;
}

export class RolloutWatch {
  private ws: WebSocket | null = null;
  private attempt = 0;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private stopped = true;
  reconnects = 0;

  constructor(
    private readonly url: () => string,
    private readonly cb: RolloutWatchCallbacks,
  ) {}

  get running(): boolean {
    return !this.stopped;
  }

  start(): void {
    if (!this.stopped) return;
    this.stopped = false;
    this.attempt = 0;
    this.connect();
  }

  stop(): void {
    this.stopped = true;
    if (this.timer) clearTimeout(this.timer);
    this.timer = null;
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      ws.onopen = ws.onclose = ws.onerror = ws.onmessage = null;
      ws.close(1000, 'page closed the stream');
    }
  }

  private connect(): void {
    const ws = new WebSocket(this.url());
    this.ws = ws;
    ws.onopen = () => {
      this.attempt = 0;
      this.cb.onState(true, '');
    };
    ws.onmessage = (ev: MessageEvent) => {
      if (typeof ev.data !== 'string') return;
      const e = parseRolloutEvent(ev.data);
      if (e) this.cb.onEvent(e);
    };
    ws.onerror = () => {
      // followed by onclose
    };
    ws.onclose = (ev: CloseEvent) => {
      if (this.ws !== ws || this.stopped) return;
      this.ws = null;
      this.cb.onState(false, ev.reason || `code ${ev.code}`);
      const delay = backoffMs(this.attempt++);
      this.reconnects++;
      this.timer = setTimeout(() => {
        this.timer = null;
        if (!this.stopped) this.connect();
      }, delay);
    };
  }
}
