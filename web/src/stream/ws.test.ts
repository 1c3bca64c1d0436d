import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { PositionStream, watchUrl, type ConnState } from './ws';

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

describe('watchUrl', () => {
  it('follows the page protocol and encodes the token', () => {
    expect(watchUrl({ protocol: 'http:', host: '127.0.0.1:8080' }, 'uwb_a_b')).toBe('ws://127.0.0.1:8080/v1/positions:watch?access_token=uwb_a_b');
    expect(watchUrl({ protocol: 'https:', host: 'site.example' }, 'a+b')).toBe('wss://site.example/v1/positions:watch?access_token=a%2Bb');
  });
});

describe('PositionStream', () => {
  beforeEach(() => {
    FakeSocket.all = [];
    vi.useFakeTimers();
    vi.stubGlobal('WebSocket', FakeSocket);
  });
  afterEach(() => {
    vi.useRealTimers();
    vi.unstubAllGlobals();
  });

  const make = (refused: () => Promise<boolean> = async () => true) => {
    const states: ConnState[] = [];
    const updates: string[] = [];
    const bad: string[] = [];
    const s = new PositionStream(() => 'ws://x/v1/positions:watch', {
      onUpdate: (u) => updates.push(u.tag_id),
      onState: (st) => states.push(st),
      onMalformed: (m) => bad.push(m),
      onRefused: refused,
    });
    return { s, states, updates, bad };
  };

  it('delivers frames, counts malformed ones, reconnects with backoff after the stream ends', async () => {
    const { s, states, updates, bad } = make();
    s.start();
    expect(FakeSocket.all.length).toBe(1);
    const ws = FakeSocket.all[0];
    ws.onopen!();
    ws.onmessage!({ data: '{"tag_id":"0x0000000000000007","t_ns":"1"}' });
    ws.onmessage!({ data: '{oops' });
    expect(updates).toEqual(['0x0000000000000007']);
    expect(bad[0]).toMatch(/bad JSON/);
    ws.onclose!({ code: 1011, reason: 'UNAVAILABLE: shutting down' });
    expect(states).toEqual(['connecting', 'open', 'closed']);
    vi.advanceTimersByTime(499);
    await vi.advanceTimersByTimeAsync(1);
    expect(FakeSocket.all.length).toBe(2); // first retry within 500 ms
    expect(s.reconnects).toBe(1);
    s.stop();
    expect(FakeSocket.all[1].closed).toBe(true);
    expect(states[states.length - 1]).toBe('closed');
  });

  it('a refused upgrade asks onRefused; false stops reconnecting', async () => {
    const asked: number[] = [];
    const { s } = make(async () => {
      asked.push(1);
      return false;
    });
    s.start();
    FakeSocket.all[0].onclose!({ code: 1006, reason: '' });
    await vi.runAllTimersAsync();
    expect(asked.length).toBe(1);
    expect(FakeSocket.all.length).toBe(1);
  });

  it('keeps retrying while the server is away, with growing delays', async () => {
    const { s } = make(async () => true);
    s.start();
    for (let i = 0; i < 4; i++) {
      FakeSocket.all[FakeSocket.all.length - 1].onclose!({ code: 1006, reason: '' });
      await vi.advanceTimersByTimeAsync(10000);
    }
    expect(FakeSocket.all.length).toBe(5);
    s.stop();
  });
});
