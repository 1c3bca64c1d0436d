// The live position stream: WebSocket /v1/positions:watch?access_token=<token> on the page's origin
// (ws: or wss: following the page), one JSON PositionUpdate per text frame. Reconnects with
// exponential backoff (backoffMs) until stop(). Main thread only; callbacks run on it.
import type { PositionUpdate } from '../api/types';
import { parsePositionUpdate } from '../api/json';
import { backoffMs } from './batch';

export type ConnState = 'open' | 'connecting' | 'closed';

export interface StreamCallbacks {
  onUpdate(u: PositionUpdate): void;
  onState(s: ConnState, detail: string): void;
  onMalformed(message: string): void;
  /** Called after a close that was not an open stream (e.g. the upgrade was refused); may return
   *  false to stop reconnecting (the token is bad). */
  onRefused(): Promise<boolean>;
}

export function watchUrl(loc: { protocol: string; host: string }, token: string): string {
  const proto = loc.protocol === 'https:' ? 'wss:' : 'ws:';
  return `${proto}//${loc.host}/v1/positions:watch?access_token=${encodeURIComponent(token)}`;
}

export class PositionStream {
  private ws: WebSocket | null = null;
  private attempt = 0;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private stopped = true;
  reconnects = 0;

  constructor(
    private readonly url: () => string,
    private readonly cb: StreamCallbacks,
  ) {}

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
    this.cb.onState('closed', 'stopped');
  }

  private connect(): void {
    this.cb.onState('connecting', this.attempt ? `retry ${this.attempt}` : '');
    let opened = false;
    const ws = new WebSocket(this.url());
    this.ws = ws;
    ws.onopen = () => {
      opened = true;
      this.attempt = 0;
      this.cb.onState('open', '');
    };
    ws.onmessage = (ev: MessageEvent) => {
      if (typeof ev.data !== 'string') return;
      try {
        this.cb.onUpdate(parsePositionUpdate(ev.data));
      } catch (e) {
        this.cb.onMalformed((e as Error).message);
      }
    };
    ws.onerror = () => {
      // followed by onclose, which decides
    };
    ws.onclose = (ev: CloseEvent) => {
      if (this.ws !== ws || this.stopped) return;
      this.ws = null;
      const why = ev.reason || `code ${ev.code}`;
      this.cb.onState('closed', opened ? `stream ended: ${why}` : 'could not connect');
      const retry = () => {
        if (this.stopped) return;
        const delay = backoffMs(this.attempt++);
        this.reconnects++;
        this.timer = setTimeout(() => {
          this.timer = null;
          if (!this.stopped) this.connect();
        }, delay);
      };
      if (opened) retry();
      else
        void this.cb.onRefused().then((again) => {
          if (again) retry();
          else this.stop();
        });
    };
  }
}
