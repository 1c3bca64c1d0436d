import { describe, expect, it } from 'vitest';
import { anchorPatch, describeChanges } from './survey-edit';
import type { Anchor } from './types';

const a: Anchor = {
  id: 'A1', site_id: '0', x_m: 0.81, y_m: 3.63, z_m: 3.01, antenna_delay_ticks: 16385, device_id: '2',
  surveyed_at_ms: '0', method: '', notes: '', version: '4', created_at_ms: '0', updated_at_ms: '0',
};

describe('anchorPatch', () => {
  it('sends only the members that changed', () => {
    expect(anchorPatch(a, { x: '0.81', y: '3.63', z: '3.01', delay: '16385' })).toEqual({});
    expect(anchorPatch(a, { x: '1.25', y: '3.63', z: ' 3.01 ', delay: '16390' })).toEqual({ x_m: 1.25, antenna_delay_ticks: 16390 });
  });

  it('names the bad input', () => {
    expect(() => anchorPatch(a, { x: 'abc', y: '3.63', z: '3.01', delay: '16385' })).toThrow('anchor A1: x (m) "abc" is not a number');
    expect(() => anchorPatch(a, { x: '1', y: '', z: '3.01', delay: '16385' })).toThrow(/y \(m\)/);
    expect(() => anchorPatch(a, { x: '1', y: '2', z: '3', delay: '70000' })).toThrow(/0\.\.65535/);
    expect(() => anchorPatch(a, { x: '1', y: '2', z: '3', delay: '1.5' })).toThrow(/integer/);
  });
});

describe('describeChanges', () => {
  it('renders old -> new per field and keeps unknown shapes readable', () => {
    expect(describeChanges('{"x_m": {"old": 1.0, "new": 1.25}, "notes": {"old": "", "new": "moved"}}')).toBe('x_m 1 → 1.25, notes "" → "moved"');
    expect(describeChanges('{}')).toBe('no field changes');
    expect(describeChanges('{"id": "A1"}')).toBe('id "A1"');
    expect(describeChanges('not json')).toBe('not json');
  });
});
