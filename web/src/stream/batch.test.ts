import { describe, expect, it } from 'vitest';
import { backoffMs, FrameBatcher, latestPerTag, median, StreamStats, TagRate } from './batch';
import type { PositionUpdate } from '../api/types';

const upd = (tag: string, tNs: string, dropped = '0'): PositionUpdate => ({
  tag_id: tag, t_ns: tNs, server: null, tag: null, discrepancy_m: 0, discrepancy_normalised: 0,
  cross_check: 'CROSS_CHECK_NO_DATA', diverged_since_ns: '0', measurements: [], dropped_before: dropped, asked_rate_hz: 0, achieved_rate_hz: 0,
});

describe('FrameBatcher', () => {
  it('delivers everything pushed before a frame in one batch, one frame scheduled at a time', () => {
    const frames: Array<() => void> = [];
    const batches: number[][] = [];
    const b = new FrameBatcher<number>((cb) => frames.push(cb), (x) => batches.push(x));
    for (let i = 0; i < 500; i++) b.push(i); // 50 tags x 10 Hz worth in one frame
    expect(frames.length).toBe(1);
    expect(batches.length).toBe(0);
    frames.shift()!();
    expect(batches.length).toBe(1);
    expect(batches[0].length).toBe(500);
    expect(batches[0][499]).toBe(499);
    b.push(7);
    expect(frames.length).toBe(1);
    frames.shift()!();
    expect(batches[1]).toEqual([7]);
    frames.length = 0;
    b.flush(); // nothing pending: no empty batch
    expect(batches.length).toBe(2);
  });

  it('with a minimum interval, early frames are skipped and items keep collecting', () => {
    let now = 0;
    const frames: Array<() => void> = [];
    const batches: number[][] = [];
    const b = new FrameBatcher<number>((cb) => frames.push(cb), (x) => batches.push(x), 50, () => now);
    b.push(1);
    frames.shift()!(); // t = 0: first flush is due at once
    expect(batches).toEqual([[1]]);
    b.push(2);
    now = 16;
    frames.shift()!(); // too early: re-scheduled, nothing delivered
    expect(batches.length).toBe(1);
    expect(frames.length).toBe(1);
    b.push(3);
    expect(frames.length).toBe(1); // still one frame pending
    now = 50;
    frames.shift()!();
    expect(batches).toEqual([[1], [2, 3]]);
    expect(frames.length).toBe(0);
  });

  it('latestPerTag keeps the newest update of each tag', () => {
    const m = latestPerTag([upd('1', '10'), upd('2', '11'), upd('1', '12')]);
    expect([...m.keys()]).toEqual(['1', '2']);
    expect(m.get('1')!.t_ns).toBe('12');
  });
});

describe('backoffMs', () => {
  it('doubles from 500 ms up to the 10 s cap with jitter in [0.5, 1)', () => {
    expect(backoffMs(0, () => 0.999999)).toBe(500);
    expect(backoffMs(0, () => 0)).toBe(250);
    expect(backoffMs(3, () => 0.999999)).toBe(4000);
    expect(backoffMs(20, () => 0.999999)).toBe(10000);
    expect(backoffMs(20, () => 0)).toBe(5000);
  });
});

describe('loss accounting', () => {
  it('sums dropped_before and counts per tag', () => {
    const s = new StreamStats();
    s.add(upd('1', '1000000000'));
    s.add(upd('1', '1100000000', '3'));
    s.add(upd('2', '1100000000', '18446744073709'));
    expect(s.received).toBe(3);
    expect(s.dropped).toBe(3 + 18446744073709);
    expect(s.tags.get('1')!.count).toBe(2);
  });

  it('TagRate: rate over the window and gaps against the median interval', () => {
    const r = new TagRate(5, 3);
    let t = 100;
    for (let i = 0; i < 30; i++) { r.add(t); t += 0.1; }
    expect(r.rateHz()).toBeCloseTo(10, 6);
    expect(r.gaps).toBe(0);
    t += 1.0; // a 1.1 s hole
    r.add(t);
    expect(r.gaps).toBe(1);
    expect(r.longestGapS).toBeCloseTo(1.1, 6);
    r.add(t + 0.1);
    expect(r.gaps).toBe(1);
  });

  it('median', () => {
    expect(median([3, 1, 2])).toBe(2);
    expect(median([4, 1, 2, 3])).toBe(2.5);
    expect(median([])).toBe(0);
  });
});
