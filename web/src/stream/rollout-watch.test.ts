import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { RolloutWatch } from './rollout-watch';

class FakeSocket {
  static all: FakeSocket[] = [];
  onopen: (() => void) | null = null;
  onclose: ((ev: { code: number; reason: string }) => void) | null = null;
  onerror: (() => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  closed = false;
  constructor(readonly url: string) {
    FakeSocket.all.push(this);
  }
  close(): void {
    this.closed = true;
  }
}

describe('RolloutWatch', () => {
  beforeEach(() => {
    FakeSocket.all = [];
    vi.useFakeTimers();
    vi.stubGlobal('WebSocket', FakeSocket);
  });
  afterEach(() => {
    vi.useRealTimers();
    vi.unstubAllGlobals();
  });

  it('delivers events, reports the close (the page polls) and reconnects with backoff', () => {
    const states: Array<[boolean, string]> = [];
    const ids: number[] = [];
    const w = new RolloutWatch(() => 'ws://x/v1/rollouts:watch?id=0', {
      onEvent: (e) => ids.push(e.rollout_id),
      onState: (open, d) => states.push([open, d]),
    });
    w.start();
    expect(FakeSocket.all).toHaveLength(1);
    FakeSocket.all[0].onopen!();
    FakeSocket.all[0].onmessage!({ data: '{"rollout_id":3,"state":"running"}' });
    FakeSocket.all[0].onmessage!({ data: 'not json' });
    expect(ids).toEqual([3]);
    FakeSocket.all[0].onclose!({ code: 1011, reason: 'UNAVAILABLE: shutting down' });
    expect(states).toEqual([[true, ''], [false, 'UNAVAILABLE: shutting down']]);
    vi.advanceTimersByTime(10000);
    expect(FakeSocket.all).toHaveLength(2);
    FakeSocket.all[1].onopen!();
    expect(states.at(-1)).toEqual([true, '']);
    w.stop();
    expect(FakeSocket.all[1].closed).toBe(true);
    vi.advanceTimersByTime(20000);
    expect(FakeSocket.all).toHaveLength(2);
    expect(w.reconnects).toBe(1);
  });
});
