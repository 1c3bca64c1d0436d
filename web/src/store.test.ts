import { describe, expect, it } from 'vitest';
import { Store, Topic, TRAIL_POINTS } from './store';
import type { PositionUpdate } from './api/types';

const upd = (i: number, valid = true): PositionUpdate => ({
  tag_id: '1', t_ns: String(1e9 + i * 1e8), discrepancy_m: 0, discrepancy_normalised: 0,
  server: { valid, position: { x_m: i, y_m: -i, z_m: 1 }, covariance_m2: [0.01, 0, 0, 0.01, 0, 0.04] },
  tag: null, cross_check: 'CROSS_CHECK_AGREE', diverged_since_ns: '0', measurements: [], dropped_before: i === 3 ? '2' : '0', asked_rate_hz: 0, achieved_rate_hz: 0,
});

describe('Store', () => {
  it('keeps the latest update, a bounded trail of valid server estimates, and the loss counts', () => {
    const s = new Store();
    for (let i = 0; i < TRAIL_POINTS + 10; i++) s.ingest(upd(i));
    s.ingest(upd(999, false));
    const t = s.tags.get('1')!;
    expect(t.latest.t_ns).toBe(String(1e9 + 999 * 1e8));
    expect(t.trail.length).toBe(TRAIL_POINTS);
    expect(t.trail[t.trail.length - 1]).toEqual([TRAIL_POINTS + 9, -(TRAIL_POINTS + 9)]); // the invalid one is not in the trail
    expect(s.stats.received).toBe(TRAIL_POINTS + 11);
    expect(s.stats.dropped).toBe(2);
    expect(t.diag.length).toBe(TRAIL_POINTS + 11);
  });

  it('filter settings: config values, else the documented defaults', () => {
    const s = new Store();
    expect(s.filter()).toEqual({ sigma: 0.1, sigmaFromConfig: false, mode: '3d', fixedHeight: undefined });
    s.settings = { filter: { mode: 'fixed_height', fixed_height_m: 1.2, range_sigma_m: 0.05 } };
    expect(s.filter()).toEqual({ sigma: 0.05, sigmaFromConfig: true, mode: 'fixed_height', fixedHeight: 1.2 });
    s.settings = { filter: { range_sigma_m: null } };
    expect(s.filter().sigma).toBe(0.1);
  });

  it('Topic delivers to every subscriber until it unsubscribes', () => {
    const t = new Topic<number>();
    const got: number[] = [];
    const off = t.on((v) => got.push(v));
    t.emit(1);
    off();
    t.emit(2);
    expect(got).toEqual([1]);
  });
});
