// A WebSocket that reconnects with exponential backoff (backoffMs) until stop(): the one connection
// loop behind every live stream of the dashboard (positions, rollout events). It hands text frames
// to its owner and asks the owner after each close whether to try again. Main thread only;
// callbacks run on it.
import { backoffMs } from './batch';

export interface SocketHooks {
  /** A new connection attempt starts; attempt is 0 for the first one after start() or an open. */
  onConnecting?(attempt: number): void;
  onOpen(): void;
  onText(data: string): void;
  /** The connection closed (not by stop()). opened: it had opened. Return (or resolve to) false to
   *  stop reconnecting; the socket then stops as stop() would. */
  onClose(opened: boolean, reason: string): boolean | Promise<boolean>;
}

export class ReconnectingSocket {
  private ws: WebSocket | null = null;
  private attempt = 0;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private stopped = true;
  /** Reconnection attempts scheduled since construction. */
  reconnects = 0;

  constructor(
    private readonly url: () => string,
    private readonly hooks: SocketHooks,
    private readonly onStopped: () => void = () => {},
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
    this.onStopped();
  }

  private connect(): void {
    this.hooks.onConnecting?.(this.attempt);
    let opened = false;
    const ws = new WebSocket(this.url());
    this.ws = ws;
    ws.onopen = () => {
      opened = true;
      this.attempt = 0;
      this.hooks.onOpen();
    };
    ws.onmessage = (ev: MessageEvent) => {
      if (typeof ev.data === 'string') this.hooks.onText(ev.data);
    };
    ws.onerror = () => {
      // always followed by onclose, which decides
    };
    ws.onclose = (ev: CloseEvent) => {
      if (this.ws !== ws || this.stopped) return;
      this.ws = null;
      const again = this.hooks.onClose(opened, ev.reason || `code ${ev.code}`);
      if (typeof again === 'boolean') this.afterClose(again);
      else void again.then((a) => this.afterClose(a));
    };
  }

  private afterClose(again: boolean): void {
    if (this.stopped) return;
    if (!again) {
      this.stop();
      return;
    }
    const delay = backoffMs(this.attempt++);
    this.reconnects++;
    this.timer = setTimeout(() => {
      this.timer = null;
      if (!this.stopped) this.connect();
    }, delay);
  }
}
