import { describe, expect, it } from 'vitest';
import { DiagBuffer } from './diag';
import type { PositionUpdate } from '../api/types';
import { parseRoute, routeHash } from '../router';

const upd = (tNs: string, ms: Array<[string, number, number, string]>): PositionUpdate => ({
  tag_id: '1', t_ns: tNs, server: null, tag: null, discrepancy_m: 0, discrepancy_normalised: 0,
  cross_check: 'CROSS_CHECK_AGREE', diverged_since_ns: '0', dropped_before: '0', asked_rate_hz: 0, achieved_rate_hz: 0,
  measurements: ms.map(([a, i, r, res]) => ({ anchor_device_id: a, innovation_m: i, test_ratio: r, result: res })),
});

describe('DiagBuffer', () => {
  it('aligns per-anchor series on update times with nulls for missing anchors', () => {
    const b = new DiagBuffer(10);
    b.add(upd('1000000000', [['2', 0.01, 0.1, 'fused'], ['10', -0.02, 0.3, 'fused']]));
    b.add(upd('1100000000', [['2', 0.03, 1.4, 'rejected_gate']]));
    expect(b.anchors()).toEqual(['2', '10']);
    const [xs, a2, a10] = b.series('innovation');
    expect(xs[0]).toBeCloseTo(-0.1, 9);
    expect(xs[1]).toBe(0);
    expect(a2).toEqual([0.01, 0.03]);
    expect(a10).toEqual([-0.02, null]);
    expect(b.series('testRatio')[1]).toEqual([0.1, 1.4]);
    expect(b.resultCounts().get('2')!.get('rejected_gate')).toBe(1);
  });

  it('keeps only the newest `capacity` updates', () => {
    const b = new DiagBuffer(3);
    for (let i = 0; i < 5; i++) b.add(upd(String(i * 100000000), [['2', i, 0, 'fused']]));
    expect(b.length).toBe(3);
    expect(b.series('innovation')[1]).toEqual([2, 3, 4]);
  });
});

describe('routes', () => {
  it('parses every route and defaults to the map', () => {
    expect(parseRoute('')).toEqual({ name: 'map' });
    expect(parseRoute('#/nowhere')).toEqual({ name: 'map' });
    expect(parseRoute('#/survey')).toEqual({ name: 'survey' });
    expect(parseRoute('#/devices')).toEqual({ name: 'devices' });
    expect(parseRoute('#/calibrate')).toEqual({ name: 'calibrate' });
    expect(routeHash({ name: 'calibrate' })).toBe('#/calibrate');
    expect(parseRoute('#/login')).toEqual({ name: 'login' });
    expect(parseRoute('#/diagnostics')).toEqual({ name: 'diagnostics', tagId: null });
    expect(parseRoute('#/diagnostics/18446744073709551615')).toEqual({ name: 'diagnostics', tagId: '18446744073709551615' });
    expect(routeHash({ name: 'diagnostics', tagId: '1' })).toBe('#/diagnostics/1');
    expect(routeHash({ name: 'devices' })).toBe('#/devices');
  });
});
