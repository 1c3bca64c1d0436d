// The site's radio layout in the page's form (math/los.ts Layout) from and to the REST JSON
// (sites.proto Site.walls / Site.obstacles), with the proto's defaults (wall 3 m high, 6 dB;
// obstacle z 0..3 m, 10 dB), and the checks the server makes, so a drawn wall or obstacle is refused
// at once with the same words (daemon/store/site_layout.cpp; the server checks again). Pure.
import type { SiteObstacle, SiteWall, Site } from '../api/types';
import { wrapped } from '../api/json';
import type { Layout, Obstacle, Wall, XY } from './los';

export const WALL_DEFAULTS = { height: 3, attenuationDb: 6 };
export const OBSTACLE_DEFAULTS = { zMin: 0, zMax: 3, attenuationDb: 10 };
export const MAX_WALLS = 256;
export const MAX_OBSTACLES = 256;
export const MAX_OBSTACLE_VERTICES = 16;

const pt = (v: { x_m?: number; y_m?: number } | undefined): XY => ({ x: v?.x_m ?? 0, y: v?.y_m ?? 0 });
const body = (p: XY) => ({ x_m: p.x, y_m: p.y });

export function layoutOf(site: Pick<Site, 'walls' | 'obstacles'> | null | undefined): Layout {
  const walls: Wall[] = (site?.walls ?? []).map((w) => ({
    a: pt(w.from),
    b: pt(w.to),
    height: wrapped(w.height_m) ?? WALL_DEFAULTS.height,
    attenuationDb: wrapped(w.attenuation_db) ?? WALL_DEFAULTS.attenuationDb,
  }));
  const obstacles: Obstacle[] = (site?.obstacles ?? []).map((o) => ({
    footprint: (o.footprint ?? []).map(pt),
    zMin: wrapped(o.z_min_m) ?? OBSTACLE_DEFAULTS.zMin,
    zMax: wrapped(o.z_max_m) ?? OBSTACLE_DEFAULTS.zMax,
    attenuationDb: wrapped(o.attenuation_db) ?? OBSTACLE_DEFAULTS.attenuationDb,
    name: o.name ?? '',
  }));
  return { walls, obstacles };
}

export function wallsBody(walls: readonly Wall[]): SiteWall[] {
  return walls.map((w) => ({ from: body(w.a), to: body(w.b), height_m: w.height, attenuation_db: w.attenuationDb }));
}

export function obstaclesBody(obstacles: readonly Obstacle[]): SiteObstacle[] {
  return obstacles.map((o) => ({
    footprint: o.footprint.map(body),
    z_min_m: o.zMin,
    z_max_m: o.zMax,
    attenuation_db: o.attenuationDb,
    ...(o.name ? { name: o.name } : {}),
  }));
}

const finite = (...v: number[]) => v.every((x) => Number.isFinite(x) && Math.abs(x) <= 10000);

/** What the server would refuse about this wall (as "site.walls[i]: ..."), or null. */
export function wallProblem(w: Wall, i: number): string | null {
  const at = `site.walls[${i}]`;
  if (!finite(w.a.x, w.a.y, w.b.x, w.b.y, w.height)) return `${at}: a value is not a finite number within 10 km`;
  if (Math.hypot(w.b.x - w.a.x, w.b.y - w.a.y) < 1e-3) return `${at}: zero length`;
  if (!(w.height > 0)) return `${at}: height_m must be > 0`;
  if (!(Number.isFinite(w.attenuationDb) && w.attenuationDb >= 0)) return `${at}: attenuation_db must be >= 0`;
  return null;
}

/** What the server would refuse about this obstacle (as "site.obstacles[i]: ..."), or null. */
export function obstacleProblem(o: Obstacle, i: number): string | null {
  const at = `site.obstacles[${i}]`;
  const n = o.footprint.length;
  if (n < 3 || n > MAX_OBSTACLE_VERTICES) return `${at}: footprint needs 3..${MAX_OBSTACLE_VERTICES} vertices, got ${n}`;
  if (!o.footprint.every((v) => finite(v.x, v.y)) || !finite(o.zMin, o.zMax)) return `${at}: a value is not a finite number within 10 km`;
  if (o.zMin > o.zMax) return `${at}: z_min_m > z_max_m`;
  if (!(Number.isFinite(o.attenuationDb) && o.attenuationDb >= 0)) return `${at}: attenuation_db must be >= 0`;
  if (new TextEncoder().encode(o.name).length > 64) return `${at}.name: at most 64 bytes`;
  return null;
}

/** The first problem of a whole layout, or null. */
export function layoutProblem(l: Layout): string | null {
  if (l.walls.length > MAX_WALLS) return `site.walls: ${l.walls.length} walls, at most ${MAX_WALLS}`;
  if (l.obstacles.length > MAX_OBSTACLES) return `site.obstacles: ${l.obstacles.length} obstacles, at most ${MAX_OBSTACLES}`;
  for (let i = 0; i < l.walls.length; i++) {
    const p = wallProblem(l.walls[i], i);
    if (p) return p;
  }
  for (let i = 0; i < l.obstacles.length; i++) {
    const p = obstacleProblem(l.obstacles[i], i);
    if (p) return p;
  }
  return null;
}
