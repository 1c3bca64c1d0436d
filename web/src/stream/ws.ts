// The live position stream: WebSocket /v1/positions:watch?access_token=<token> on the page's origin
// (ws: or wss: following the page), one JSON PositionUpdate per text frame. Reconnects with
// backoff (ReconnectingSocket) until stop(), or until onRefused says the token is bad. Main thread only; callbacks run on it.
import type { PositionUpdate } from '../api/types';
import { parsePositionUpdate } from '../api/json';
import { ReconnectingSocket } from './reconnecting-socket';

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
  private readonly socket: ReconnectingSocket;

  constructor(url: () => string, cb: StreamCallbacks) {
    this.socket = new ReconnectingSocket(
      url,
      {
        onConnecting: (attempt) => cb.onState('connecting', attempt ? `retry ${attempt}` : ''),
        onOpen: () => cb.onState('open', ''),
        onText: (data) => {
          try {
            cb.onUpdate(parsePositionUpdate(data));
          } catch (e) {
            cb.onMalformed((e as Error).message);
          }
        },
        onClose: (opened, why) => {
          cb.onState('closed', opened ? `stream ended: ${why}` : 'could not connect');
          return opened ? true : cb.onRefused();
        },
      },
      () => cb.onState('closed', 'stopped'),
    );
  }

  get reconnects(): number {
    return this.socket.reconnects;
  }

  start(): void {
    this.socket.start();
  }

  stop(): void {
    this.socket.stop();
  }
}
