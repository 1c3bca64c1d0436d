// Dilution of precision of range-only (TWR) positioning and the expected-error grid of the accuracy
// heatmap. Pure maths, no DOM. Units: metres.
//
// For a tag at p and anchors a_i the linearised range model has rows u_i = (p - a_i) / |p - a_i|
// (no clock term: two-way ranging). With G = (H'H)^-1 the horizontal DOP is sqrt(G_xx + G_yy) and the
// expected horizontal error (1-sigma, RMS radial) is HDOP * sigma_range.
// Mode "3d": x, y, z are estimated (rows u_i in 3-D, 3x3 inverse, needs >= 3 anchors not coplanar
// with the tag in a degenerate way). Mode "fixed_height": z is known, only x, y are estimated (rows
// are the x, y parts of the 3-D unit vectors, 2x2 inverse, needs >= 2 anchors not in line with p).
// Degenerate geometry (singular or nearly singular H'H) gives Infinity.
// LOS-aware (issue 12): with the site's walls and obstacles (math/los.ts, the gateway's own test),
// an anchor counts for a cell only when the straight link from the cell's centre (at the tag
// height) to the anchor is in line of sight.
import { EMPTY_LAYOUT, prepareLayout, visibleAnchors, type Layout } from './los';

export interface Vec3 {
  x: number;
  y: number;
  z: number;
}

export type DopMode = '3d' | 'fixed_height';

/** Relative conditioning below which H'H counts as singular (determinant vs. the trace's power). */
const SINGULAR = 1e-9;

export function hdop(p: Vec3, anchors: readonly Vec3[], mode: DopMode): number {
  let sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  let used = 0;
  for (const a of anchors) {
    const dx = p.x - a.x, dy = p.y - a.y, dz = p.z - a.z;
    const r = Math.sqrt(dx * dx + dy * dy + dz * dz);
    if (r < 1e-6) continue; // on top of the anchor: direction undefined
    const ux = dx / r, uy = dy / r, uz = dz / r;
    sxx += ux * ux; sxy += ux * uy; syy += uy * uy;
    sxz += ux * uz; syz += uy * uz; szz += uz * uz;
    used++;
  }
  if (mode === 'fixed_height') {
    if (used < 2) return Infinity;
    const det = sxx * syy - sxy * sxy;
    const tr = sxx + syy;
    if (!(det > SINGULAR * tr * tr)) return Infinity;
    // trace of the 2x2 inverse = (sxx + syy) / det
    return Math.sqrt(tr / det);
  }
  if (used < 3) return Infinity;
  // 3x3 symmetric inverse by cofactors; only the xx and yy diagonal entries are needed.
  const c00 = syy * szz - syz * syz;
  const c11 = sxx * szz - sxz * sxz;
  const c01 = -(sxy * szz - syz * sxz);
  const c02 = sxy * syz - syy * sxz;
  const det = sxx * c00 + sxy * c01 + sxz * c02;
  const tr = sxx + syy + szz;
  if (!(det > SINGULAR * tr * tr * tr)) return Infinity;
  return Math.sqrt((c00 + c11) / det);
}

export interface GridSpec {
  /** South-west corner of the first cell, metres. */
  x0: number;
  y0: number;
  /** Cell size, metres. */
  cell: number;
  cols: number;
  rows: number;
}

export interface ErrorGrid extends GridSpec {
  /** Expected horizontal error at each cell centre, metres; row-major from y0 upwards; Infinity where degenerate. */
  error: Float64Array;
  /** Largest finite value on the grid (0 when none is finite). */
  maxFinite: number;
  minFinite: number;
  /** Cells with Infinity. */
  degenerate: number;
  /** Anchors in line of sight of each cell centre (same order as `error`). */
  losAnchors: Uint16Array;
  /** Cells that see fewer than 4 anchors in line of sight. */
  underFourLos: number;
}

/** A grid covering the anchors' bounding box plus `margin`, with at most `maxCells` on the long side. */
export function gridAround(anchors: readonly Vec3[], margin = 2, maxCells = 160, minCell = 0.05): GridSpec {
  let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
  for (const a of anchors) {
    minX = Math.min(minX, a.x); maxX = Math.max(maxX, a.x);
    minY = Math.min(minY, a.y); maxY = Math.max(maxY, a.y);
  }
  if (!Number.isFinite(minX)) { minX = 0; minY = 0; maxX = 10; maxY = 10; }
  minX -= margin; minY -= margin; maxX += margin; maxY += margin;
  const long = Math.max(maxX - minX, maxY - minY);
  const cell = Math.max(minCell, long / maxCells);
  return {
    x0: minX,
    y0: minY,
    cell,
    cols: Math.max(1, Math.ceil((maxX - minX) / cell)),
    rows: Math.max(1, Math.ceil((maxY - minY) / cell)),
  };
}

/** Expected horizontal error HDOP * sigma at every cell centre, the tag at height `tagZ`, from the
 *  anchors in line of sight of the cell over `layout` (default: no walls, every anchor counts). */
export function errorGrid(spec: GridSpec, anchors: readonly Vec3[], tagZ: number, sigma: number, mode: DopMode,
  layout: Layout = EMPTY_LAYOUT): ErrorGrid {
  const error = new Float64Array(spec.cols * spec.rows);
  const losAnchors = new Uint16Array(spec.cols * spec.rows);
  let maxFinite = 0, minFinite = Infinity, degenerate = 0, underFourLos = 0;
  const prepared = prepareLayout(layout);
  for (let r = 0; r < spec.rows; r++) {
    const y = spec.y0 + (r + 0.5) * spec.cell;
    for (let c = 0; c < spec.cols; c++) {
      const x = spec.x0 + (c + 0.5) * spec.cell;
      const p = { x, y, z: tagZ };
      const seen = visibleAnchors(p, anchors, prepared);
      const e = hdop(p, seen, mode) * sigma;
      error[r * spec.cols + c] = e;
      losAnchors[r * spec.cols + c] = seen.length;
      if (seen.length < 4) underFourLos++;
      if (Number.isFinite(e)) {
        if (e > maxFinite) maxFinite = e;
        if (e < minFinite) minFinite = e;
      } else degenerate++;
    }
  }
  return { ...spec, error, maxFinite, minFinite: Number.isFinite(minFinite) ? minFinite : 0, degenerate, losAnchors, underFourLos };
}

/** Colour of a DOP value (error / sigma) as RGBA bytes: green at <= 1, yellow at 3, red at >= 6,
 *  translucent grey where degenerate. */
export function dopColour(dop: number): [number, number, number, number] {
  if (!Number.isFinite(dop)) return [90, 90, 90, 150];
  const t = Math.min(1, Math.max(0, (dop - 1) / 5)); // 1 -> 0, 6 -> 1
  const stops: Array<[number, [number, number, number]]> = [
    [0, [26, 152, 80]],
    [0.4, [254, 224, 60]],
    [1, [215, 48, 39]],
  ];
  let i = 0;
  while (i < stops.length - 2 && t > stops[i + 1][0]) i++;
  const [t0, c0] = stops[i];
  const [t1, c1] = stops[i + 1];
  const f = (t - t0) / (t1 - t0);
  return [
    Math.round(c0[0] + f * (c1[0] - c0[0])),
    Math.round(c0[1] + f * (c1[1] - c0[1])),
    Math.round(c0[2] + f * (c1[2] - c0[2])),
    140,
  ];
}

/** RGBA pixels of the grid for a canvas ImageData, top row first (the canvas' y points down). */
export function gridPixels(g: ErrorGrid, sigma: number): Uint8ClampedArray {
  const px = new Uint8ClampedArray(g.cols * g.rows * 4);
  for (let r = 0; r < g.rows; r++) {
    const srcRow = g.rows - 1 - r;
    for (let c = 0; c < g.cols; c++) {
      const col = dopColour(g.error[srcRow * g.cols + c] / sigma);
      px.set(col, (r * g.cols + c) * 4);
    }
  }
  return px;
}
