// The rollout event stream: WebSocket /v1/rollouts:watch?id=0&access_token=<token> on the page's
// origin, one JSON RolloutEvent per text frame (every rollout). While it is not open the owner polls
// (the Firmware page: GET /v1/rollouts every second); it reconnects with backoff (ReconnectingSocket)
// until stop(). Main thread only; callbacks run on it.
import { parseRolloutEvent, type RolloutEvent } from '../api/firmware';
import { ReconnectingSocket } from './reconnecting-socket';

export interface RolloutWatchCallbacks {
  onEvent(e: RolloutEvent): void;
  /** open: events flow; closed: not connected (poll), detail says why. */
  onState(open: boolean, detail: string): void;
}

export class RolloutWatch {
  private readonly socket: ReconnectingSocket;

  constructor(url: () => string, cb: RolloutWatchCallbacks) {
    this.socket = new ReconnectingSocket(url, {
      onOpen: () => cb.onState(true, ''),
      onText: (data) => {
        const e = parseRolloutEvent(data);
        if (e) cb.onEvent(e);
      },
      onClose: (_opened, why) => {
        cb.onState(false, why);
        return true;
      },
    });
  }

  get running(): boolean {
    return this.socket.running;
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
