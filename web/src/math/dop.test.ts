import { describe, expect, it } from 'vitest';
import { dopColour, errorGrid, gridAround, gridPixels, hdop, type Vec3 } from './dop';

const square = (half: number, z: number): Vec3[] => [
  { x: -half, y: -half, z },
  { x: half, y: -half, z },
  { x: half, y: half, z },
  { x: -half, y: half, z },
];

describe('hdop', () => {
  it('fixed height, 4 anchors at the corners of a square, tag at the centre in their plane: HDOP = 1', () => {
    // unit vectors at 45, 135, 225, 315 degrees: H'H = diag(sum cos^2, sum sin^2) = diag(2, 2),
    // (H'H)^-1 = diag(1/2, 1/2), HDOP = sqrt(1/2 + 1/2) = 1; N anchors evenly around: 2/sqrt(N).
    expect(hdop({ x: 0, y: 0, z: 0 }, square(1, 0), 'fixed_height')).toBeCloseTo(1, 12);
    const ring = Array.from({ length: 8 }, (_, i) => ({ x: Math.cos(i * Math.PI / 4) * 3, y: Math.sin(i * Math.PI / 4) * 3, z: 0 }));
    expect(hdop({ x: 0, y: 0, z: 0 }, ring, 'fixed_height')).toBeCloseTo(2 / Math.sqrt(8), 12);
  });

  it('fixed height with the anchors above the tag: HDOP grows by r/d', () => {
    // horizontal distance d = sqrt(2), height difference 1, r = sqrt(3): x,y parts shrink by d/r,
    // H'H = diag(2 d^2/r^2, 2 d^2/r^2) = diag(4/3, 4/3), HDOP = sqrt(3/4 + 3/4) = sqrt(3/2)
    expect(hdop({ x: 0, y: 0, z: 0 }, square(1, 1), 'fixed_height')).toBeCloseTo(Math.sqrt(1.5), 12);
  });

  it('3-D, square 1 m above the tag: the same horizontal DOP, vertical observable', () => {
    // H'H = diag(4/3, 4/3, N dz^2/r^2 = 4/3): block diagonal, so HDOP = sqrt(3/2) again
    expect(hdop({ x: 0, y: 0, z: 0 }, square(1, 1), '3d')).toBeCloseTo(Math.sqrt(1.5), 12);
  });

  it('3-D with everything in one plane: the height is unobservable, Infinity', () => {
    expect(hdop({ x: 0, y: 0, z: 0 }, square(1, 0), '3d')).toBe(Infinity);
  });

  it('collinear anchors: Infinity on their line, finite and large near it', () => {
    const line: Vec3[] = [0, 2, 4, 6].map((x) => ({ x, y: 0, z: 0 }));
    expect(hdop({ x: 10, y: 0, z: 0 }, line, 'fixed_height')).toBe(Infinity);
    const near = hdop({ x: 3, y: 0.05, z: 0 }, line, 'fixed_height');
    expect(Number.isFinite(near)).toBe(true);
    expect(near).toBeGreaterThan(10);
    expect(hdop({ x: 3, y: 3, z: 0 }, line, 'fixed_height')).toBeLessThan(near);
  });

  it('too few anchors: Infinity', () => {
    expect(hdop({ x: 0, y: 0, z: 0 }, [{ x: 1, y: 0, z: 0 }], 'fixed_height')).toBe(Infinity);
    expect(hdop({ x: 0, y: 0, z: 0 }, [{ x: 1, y: 0, z: 1 }, { x: 0, y: 1, z: 1 }], '3d')).toBe(Infinity);
    expect(hdop({ x: 0, y: 0, z: 0 }, [], '3d')).toBe(Infinity);
  });
});

describe('errorGrid', () => {
  it('symmetric layout gives a symmetric field, smallest error at the centre', () => {
    const anchors = square(4, 2.5);
    const spec = { x0: -6, y0: -6, cell: 0.5, cols: 24, rows: 24 };
    const g = errorGrid(spec, anchors, 1, 0.1, '3d');
    for (let r = 0; r < g.rows; r++)
      for (let c = 0; c < g.cols; c++) {
        const v = g.error[r * g.cols + c];
        expect(g.error[r * g.cols + (g.cols - 1 - c)]).toBeCloseTo(v, 9); // mirror in x
        expect(g.error[(g.rows - 1 - r) * g.cols + c]).toBeCloseTo(v, 9); // mirror in y
        expect(g.error[c * g.cols + r]).toBeCloseTo(v, 9); // swap x and y
      }
    const centre = hdop({ x: 0.25, y: 0.25, z: 1 }, anchors, '3d') * 0.1;
    expect(g.error[12 * g.cols + 12]).toBeCloseTo(centre, 12);
    expect(g.minFinite).toBeCloseTo(centre, 12);
    expect(g.maxFinite).toBeGreaterThan(g.minFinite);
    expect(g.degenerate).toBe(0);
  });

  it('scales linearly with the ranging sigma and counts degenerate cells', () => {
    const line: Vec3[] = [0, 2, 4].map((x) => ({ x, y: 0, z: 0 }));
    const spec = { x0: -1, y0: -1, cell: 1, cols: 6, rows: 2 }; // cell centres at y = -0.5 and 0.5
    const a = errorGrid(spec, line, 0, 0.1, 'fixed_height');
    const b = errorGrid(spec, line, 0, 0.3, 'fixed_height');
    for (let i = 0; i < a.error.length; i++) expect(b.error[i]).toBeCloseTo(3 * a.error[i], 12);
    expect(a.degenerate).toBe(0);
    const on = errorGrid({ x0: -1, y0: -0.5, cell: 1, cols: 6, rows: 1 }, line, 0, 0.1, 'fixed_height');
    expect(on.degenerate).toBe(6);
    expect(on.maxFinite).toBe(0);
  });

  it('gridAround covers the anchors plus the margin within the cell budget', () => {
    const g = gridAround([{ x: 0, y: 0, z: 0 }, { x: 10, y: 8, z: 0 }], 2, 100);
    expect(g.x0).toBe(-2);
    expect(g.y0).toBe(-2);
    expect(g.cell).toBeCloseTo(0.14, 12);
    expect(g.x0 + g.cols * g.cell).toBeGreaterThanOrEqual(12 - 1e-9);
    expect(g.y0 + g.rows * g.cell).toBeGreaterThanOrEqual(10 - 1e-9);
    expect(Math.max(g.cols, g.rows)).toBeLessThanOrEqual(101);
  });

  it('pixels: top canvas row is the northernmost grid row; colours by DOP', () => {
    const g = { x0: 0, y0: 0, cell: 1, cols: 1, rows: 2, error: new Float64Array([0.1, Infinity]), maxFinite: 0.1, minFinite: 0.1, degenerate: 1, losAnchors: new Uint16Array(2), underFourLos: 2 };
    const px = gridPixels(g, 0.1);
    expect(Array.from(px.slice(0, 4))).toEqual(dopColour(Infinity));
    expect(Array.from(px.slice(4, 8))).toEqual(dopColour(1));
    expect(dopColour(1).slice(0, 3)).toEqual([26, 152, 80]);
    expect(dopColour(100).slice(0, 3)).toEqual([215, 48, 39]);
  });

  it('LOS-aware: anchors behind a wall do not count for the cells behind it', () => {
    // 4 anchors at the corners of a 10 m square at 2.5 m, the tag plane at 1 m; a 3 m wall along
    // x = 7 from y = -1 to 11 hides the two anchors at x = 10 from every cell west of it and the
    // two at x = 0 from every cell east of it.
    const anchors: Vec3[] = [{ x: 0, y: 0, z: 2.5 }, { x: 10, y: 0, z: 2.5 }, { x: 10, y: 10, z: 2.5 }, { x: 0, y: 10, z: 2.5 }];
    const spec = { x0: 0, y0: 0, cell: 1, cols: 10, rows: 10 };
    const open = errorGrid(spec, anchors, 1, 0.1, 'fixed_height');
    const wall = { a: { x: 7, y: -1 }, b: { x: 7, y: 11 }, height: 3, attenuationDb: 6 };
    const walled = errorGrid(spec, anchors, 1, 0.1, 'fixed_height', { walls: [wall], obstacles: [] });
    expect(open.underFourLos).toBe(0);
    expect(Array.from(open.losAnchors).every((n) => n === 4)).toBe(true);
    expect(walled.underFourLos).toBe(100);
    for (let r = 0; r < 10; r++)
      for (let c = 0; c < 10; c++) {
        const i = r * 10 + c;
        expect(walled.losAnchors[i]).toBe(2);
        // the cell's error is the HDOP of the two anchors on its own side only
        const p = { x: c + 0.5, y: r + 0.5, z: 1 };
        const own = c < 7 ? [anchors[0], anchors[3]] : [anchors[1], anchors[2]];
        expect(walled.error[i]).toBeCloseTo(hdop(p, own, 'fixed_height') * 0.1, 12);
        expect(walled.error[i]).toBeGreaterThan(open.error[i]);
      }
    // a 0.5 m wall is below every link (tag at 1 m, anchors at 2.5 m): nothing changes
    const low = errorGrid(spec, anchors, 1, 0.1, 'fixed_height', { walls: [{ ...wall, height: 0.5 }], obstacles: [] });
    expect(low.underFourLos).toBe(0);
    expect(Array.from(low.error)).toEqual(Array.from(open.error));
  });

  it('LOS-aware: an obstacle prism between the anchors makes the cells with fewer than 3 LOS anchors degenerate in 3-D', () => {
    const anchors: Vec3[] = [{ x: 0, y: 0, z: 3 }, { x: 10, y: 0, z: 2 }, { x: 10, y: 10, z: 3 }, { x: 0, y: 10, z: 2 }];
    const rack = { footprint: [{ x: 4, y: -1 }, { x: 6, y: -1 }, { x: 6, y: 11 }, { x: 4, y: 11 }], zMin: 0, zMax: 4, attenuationDb: 10, name: 'rack' };
    const g = errorGrid({ x0: 0, y0: 0, cell: 2, cols: 5, rows: 5 }, anchors, 1, 0.1, '3d', { walls: [], obstacles: [rack] });
    // the centre column (x = 5) is inside the rack: it sees nothing; the others see their side's 2
    for (let r = 0; r < 5; r++) {
      expect(g.losAnchors[r * 5 + 2]).toBe(0);
      expect(g.losAnchors[r * 5 + 0]).toBe(2);
      expect(g.losAnchors[r * 5 + 4]).toBe(2);
    }
    expect(g.degenerate).toBe(25);
    expect(g.underFourLos).toBe(25);
  });
});
