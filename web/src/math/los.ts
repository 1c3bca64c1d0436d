// Expected line of sight over the site's walls and obstacle prisms (sites.proto SiteWall /
// SiteObstacle), the same tests as the gateway's planner (daemon/scheduling/site_rf.cpp
// CrossesWall / CrossesObstacle), so the dashboard's coverage agrees with the anchor sets it chooses:
//   a wall     a segment on the floor plan spanning z in [0, height_m]: a link p -> q crossing it in
//              2-D is blocked when the link's height at the crossing is within [0, height_m];
//              a link parallel to the wall never counts (grazing along it);
//   an obstacle a floor polygon (3..16 vertices, either winding) extruded over [z_min_m, z_max_m]:
//              the link is blocked when its part inside that height slab starts or ends inside the
//              polygon or crosses one of its edges.
// Pure maths, no DOM. Site frame, metres.
import type { Vec3 } from './dop';

export interface XY {
  x: number;
  y: number;
}

export interface Wall {
  a: XY;
  b: XY;
  /** m, > 0 */
  height: number;
  /** dB per crossing, >= 0 */
  attenuationDb: number;
}

export interface Obstacle {
  footprint: XY[];
  zMin: number;
  zMax: number;
  attenuationDb: number;
  name: string;
}

export interface Layout {
  walls: Wall[];
  obstacles: Obstacle[];
}

export const EMPTY_LAYOUT: Layout = { walls: [], obstacles: [] };

const cross = (ax: number, ay: number, bx: number, by: number) => ax * by - ay * bx;

/** Parameter t along p->q of the 2-D intersection of segments p-q and a-b, or null (parallel or apart). */
export function segmentIntersection(p: XY, q: XY, a: XY, b: XY): number | null {
  const rx = q.x - p.x, ry = q.y - p.y;
  const sx = b.x - a.x, sy = b.y - a.y;
  const den = cross(rx, ry, sx, sy);
  if (Math.abs(den) < 1e-12) return null;
  const apx = a.x - p.x, apy = a.y - p.y;
  const t = cross(apx, apy, sx, sy) / den;
  const u = cross(apx, apy, rx, ry) / den;
  if (t < 0 || t > 1 || u < 0 || u > 1) return null;
  return t;
}

/** Even-odd point-in-polygon (the C++ InsidePolygon). */
export function insidePolygon(poly: readonly XY[], p: XY): boolean {
  let inside = false;
  for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) {
    const a = poly[i], b = poly[j];
    if ((a.y > p.y) !== (b.y > p.y) && p.x < ((b.x - a.x) * (p.y - a.y)) / (b.y - a.y) + a.x) inside = !inside;
  }
  return inside;
}

export function crossesWall(p: Vec3, q: Vec3, w: Wall): boolean {
  const t = segmentIntersection(p, q, w.a, w.b);
  if (t === null) return false;
  const z = p.z + t * (q.z - p.z);
  return z >= 0 && z <= w.height;
}

export function crossesObstacle(p: Vec3, q: Vec3, o: Obstacle): boolean {
  if (o.footprint.length < 3) return false;
  let t0 = 0, t1 = 1;
  const dz = q.z - p.z;
  if (Math.abs(dz) < 1e-12) {
    if (p.z < o.zMin || p.z > o.zMax) return false;
  } else {
    let ta = (o.zMin - p.z) / dz, tb = (o.zMax - p.z) / dz;
    if (ta > tb) [ta, tb] = [tb, ta];
    t0 = Math.max(t0, ta);
    t1 = Math.min(t1, tb);
    if (t0 > t1) return false;
  }
  const a = { x: p.x + t0 * (q.x - p.x), y: p.y + t0 * (q.y - p.y) };
  const b = { x: p.x + t1 * (q.x - p.x), y: p.y + t1 * (q.y - p.y) };
  if (insidePolygon(o.footprint, a) || insidePolygon(o.footprint, b)) return true;
  const f = o.footprint;
  for (let i = 0, j = f.length - 1; i < f.length; j = i++) {
    if (segmentIntersection(a, b, f[j], f[i]) !== null) return true;
  }
  return false;
}

/** Walls and obstacles the straight link p -> q passes. */
export function blockers(p: Vec3, q: Vec3, layout: Layout): number {
  let n = 0;
  for (const w of layout.walls) if (crossesWall(p, q, w)) n++;
  for (const o of layout.obstacles) if (crossesObstacle(p, q, o)) n++;
  return n;
}

export function lineOfSight(p: Vec3, q: Vec3, layout: Layout): boolean {
  for (const w of layout.walls) if (crossesWall(p, q, w)) return false;
  for (const o of layout.obstacles) if (crossesObstacle(p, q, o)) return false;
  return true;
}

interface Box {
  x0: number;
  y0: number;
  x1: number;
  y1: number;
}

/** A layout with each wall's and obstacle's bounding box, for many link tests (the heatmap): a link
 *  whose own box misses a blocker's box cannot cross it, so the exact test runs only when they
 *  overlap. Same answers as lineOfSight (the boxes are closed, so touching still runs the test). */
export interface PreparedLayout {
  walls: Array<{ w: Wall; box: Box }>;
  obstacles: Array<{ o: Obstacle; box: Box }>;
}

const boxOf = (pts: readonly XY[]): Box => {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const p of pts) {
    x0 = Math.min(x0, p.x); x1 = Math.max(x1, p.x);
    y0 = Math.min(y0, p.y); y1 = Math.max(y1, p.y);
  }
  return { x0, y0, x1, y1 };
};

export function prepareLayout(layout: Layout): PreparedLayout {
  return {
    walls: layout.walls.map((w) => ({ w, box: boxOf([w.a, w.b]) })),
    obstacles: layout.obstacles.map((o) => ({ o, box: boxOf(o.footprint) })),
  };
}

export function lineOfSightPrepared(p: Vec3, q: Vec3, l: PreparedLayout): boolean {
  const x0 = Math.min(p.x, q.x), x1 = Math.max(p.x, q.x), y0 = Math.min(p.y, q.y), y1 = Math.max(p.y, q.y);
  const apart = (b: Box) => x1 < b.x0 || x0 > b.x1 || y1 < b.y0 || y0 > b.y1;
  for (const { w, box } of l.walls) if (!apart(box) && crossesWall(p, q, w)) return false;
  for (const { o, box } of l.obstacles) if (!apart(box) && crossesObstacle(p, q, o)) return false;
  return true;
}

/** The anchors in line of sight of p (`layout` may be prepared once for many calls). */
export function visibleAnchors(p: Vec3, anchors: readonly Vec3[], layout: Layout | PreparedLayout): Vec3[] {
  if (layout.walls.length === 0 && layout.obstacles.length === 0) return anchors.slice();
  const l = isPrepared(layout) ? layout : prepareLayout(layout);
  return anchors.filter((a) => lineOfSightPrepared(p, a, l));
}

function isPrepared(l: Layout | PreparedLayout): l is PreparedLayout {
  const first = l.walls[0] ?? l.obstacles[0];
  return first !== undefined && 'box' in first;
}
