// Site bounds (sites.proto SiteBounds, core/geometry/site_bounds.h): the floor polygon and height
// range where a tag can be, site frame, metres. The page checks a drawn polygon before it saves (so
// the operator sees the problem at once); the server checks again and is the authority.
import type { SiteBounds } from '../api/types';

export const MAX_BOUNDS_VERTICES = 16;

export interface XY {
  x: number;
  y: number;
}

export interface Bounds {
  floor: XY[]; // 0 = no floor bounds, else 3..16
  z?: { min: number; max: number }; // absent = no height range
}

/** The bounds of a site's JSON (absent or empty = none). */
export function boundsOf(b: SiteBounds | null | undefined): Bounds {
  const floor = (b?.floor ?? []).map((v) => ({ x: v.x_m ?? 0, y: v.y_m ?? 0 }));
  const zmin = b?.z_min_m, zmax = b?.z_max_m;
  return typeof zmin === 'number' && typeof zmax === 'number' ? { floor, z: { min: zmin, max: zmax } } : { floor };
}

/** The `site.bounds` of a PATCH body. */
export function boundsBody(b: Bounds): SiteBounds {
  const out: SiteBounds = { floor: b.floor.map((v) => ({ x_m: v.x, y_m: v.y })) };
  if (b.z) {
    out.z_min_m = b.z.min;
    out.z_max_m = b.z.max;
  }
  return out;
}

const cross = (o: XY, a: XY, b: XY) => (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);

/** Proper crossing of segments ab and cd (touching neighbours do not count). */
function segmentsCross(a: XY, b: XY, c: XY, d: XY): boolean {
  const d1 = cross(a, b, c), d2 = cross(a, b, d), d3 = cross(c, d, a), d4 = cross(c, d, b);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}

/** Twice the signed area (shoelace). */
export function area2(p: XY[]): number {
  let s = 0;
  for (let i = 0, j = p.length - 1; i < p.length; j = i++) s += p[j].x * p[i].y - p[i].x * p[j].y;
  return s;
}

/** What the server would refuse about a floor polygon (the same rules), or null when it is fine. */
export function polygonProblem(p: XY[]): string | null {
  if (p.length === 0) return null;
  if (p.length < 3) return `${p.length} vertices: a floor polygon needs at least 3`;
  if (p.length > MAX_BOUNDS_VERTICES) return `${p.length} vertices: at most ${MAX_BOUNDS_VERTICES}`;
  if (p.some((v) => !Number.isFinite(v.x) || !Number.isFinite(v.y))) return 'a vertex is not a finite number';
  let extent = 0;
  for (const v of p) extent = Math.max(extent, Math.hypot(v.x - p[0].x, v.y - p[0].y));
  if (!(Math.abs(area2(p)) > 1e-3 * extent * extent) || !(extent > 0.01)) return 'the polygon has (almost) no area';
  for (let i = 0; i < p.length; i++) {
    const inext = (i + 1) % p.length;
    for (let k = i + 1; k < p.length; k++) {
      const knext = (k + 1) % p.length;
      if (k === inext || knext === i) continue;
      if (segmentsCross(p[i], p[inext], p[k], p[knext])) return 'edges cross each other';
    }
  }
  return null;
}

/** Point in polygon (even-odd), for the map's hints. */
export function insideFloor(p: XY[], q: XY): boolean {
  let inside = false;
  for (let i = 0, j = p.length - 1; i < p.length; j = i++) {
    if (p[i].y > q.y !== p[j].y > q.y && q.x < ((p[j].x - p[i].x) * (q.y - p[i].y)) / (p[j].y - p[i].y) + p[i].x) inside = !inside;
  }
  return inside;
}
