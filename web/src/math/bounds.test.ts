import { describe, expect, it } from 'vitest';
import { boundsBody, boundsOf, insideFloor, polygonProblem } from './bounds';

const square = [{ x: 0, y: 0 }, { x: 4, y: 0 }, { x: 4, y: 3 }, { x: 0, y: 3 }];

describe('site bounds', () => {
  it('accepts a simple polygon in either winding and no polygon at all', () => {
    expect(polygonProblem(square)).toBeNull();
    expect(polygonProblem([...square].reverse())).toBeNull();
    expect(polygonProblem([])).toBeNull();
  });

  it('names what the server would refuse', () => {
    expect(polygonProblem(square.slice(0, 2))).toMatch(/at least 3/);
    expect(polygonProblem([{ x: 0, y: 0 }, { x: 6, y: 4 }, { x: 6, y: 0 }, { x: 0, y: 5 }])).toBe('edges cross each other');
    expect(polygonProblem([{ x: 0, y: 0 }, { x: 1, y: 1 }, { x: 2, y: 2 }])).toMatch(/no area/);
    expect(polygonProblem(Array.from({ length: 17 }, (_, i) => ({ x: Math.cos(i), y: Math.sin(i) })))).toMatch(/at most 16/);
    expect(polygonProblem([{ x: 0, y: 0 }, { x: NaN, y: 0 }, { x: 0, y: 1 }])).toMatch(/finite/);
  });

  it('round-trips the JSON of sites.proto, zero coordinates omitted or not', () => {
    const b = boundsOf({ floor: [{}, { x_m: 4 }, { x_m: 4, y_m: 3 }], z_min_m: 0, z_max_m: 2.5 });
    expect(b).toEqual({ floor: [{ x: 0, y: 0 }, { x: 4, y: 0 }, { x: 4, y: 3 }], z: { min: 0, max: 2.5 } });
    expect(boundsBody(b)).toEqual({ floor: [{ x_m: 0, y_m: 0 }, { x_m: 4, y_m: 0 }, { x_m: 4, y_m: 3 }], z_min_m: 0, z_max_m: 2.5 });
    expect(boundsOf(undefined)).toEqual({ floor: [] });
    expect(boundsBody({ floor: [] })).toEqual({ floor: [] });
  });

  it('tells inside from outside', () => {
    expect(insideFloor(square, { x: 1, y: 1 })).toBe(true);
    expect(insideFloor(square, { x: 5, y: 1 })).toBe(false);
  });
});
