// Site settings of the radio layout (issue 12): draw a wall (two clicks), draw an obstacle (click its
// corners; Enter or a click on the first corner closes it, Backspace drops the last, Esc cancels),
// give its heights and attenuation, remove one. Each saves the whole list with
// PATCH /v1/sites/{id}?replace_walls=true (or replace_obstacles=true) (docs/api.md); the page checks
// first with the server's rules (math/layout.ts), the server checks again and is the authority.
import type * as L from 'leaflet';
import type { App } from '../app';
import type { Site } from '../api/types';
import { layoutOf, layoutProblem, MAX_OBSTACLE_VERTICES, OBSTACLE_DEFAULTS, obstaclesBody, WALL_DEFAULTS, wallsBody } from '../math/layout';
import type { Layout, Obstacle, Wall, XY } from '../math/los';
import { numberFormDialog } from '../ui/dialog';

/** PATCHes the site with `next` as its walls and/or obstacles (only the lists that differ from the
 *  stored ones by reference are sent and replaced; name, scale, origin, rotation as they are). */
export async function saveLayout(app: App, site: Site, next: Partial<Layout>): Promise<Site> {
  const current = layoutOf(site);
  const merged: Layout = { walls: next.walls ?? current.walls, obstacles: next.obstacles ?? current.obstacles };
  const problem = layoutProblem(merged);
  if (problem) throw new Error(problem);
  const query: string[] = [];
  const body: Record<string, unknown> = {
    name: site.name,
    scale_px_per_m: site.scale_px_per_m,
    origin_x_px: site.origin_x_px,
    origin_y_px: site.origin_y_px,
    rotation_rad: site.rotation_rad,
  };
  if (next.walls) {
    query.push('replace_walls=true');
    body.walls = wallsBody(next.walls);
  }
  if (next.obstacles) {
    query.push('replace_obstacles=true');
    body.obstacles = obstaclesBody(next.obstacles);
  }
  return app.api.patch<Site>(`/v1/sites/${site.id}${query.length ? '?' + query.join('&') : ''}`, body);
}

const round = (v: number) => Math.round(v * 1000) / 1000;

/** Clicks on the map become points: `max` points finish at once; with `closeable`, Enter or a
 *  click on the first point finishes from `min` on. Resolves the points, or null when cancelled. */
export class PointsFlow {
  private points: XY[] = [];
  private cleanup: (() => void) | null = null;

  constructor(
    private readonly map: L.Map,
    private readonly say: (text: string) => void,
    private readonly draft: (points: XY[] | null) => void,
  ) {}

  get active(): boolean {
    return this.cleanup !== null;
  }

  start(what: string, min: number, max: number, closeable: boolean): Promise<XY[] | null> {
    this.points = [];
    this.say(closeable
      ? `${what}: click its corners (${min}..${max}); Enter or a click on the first corner closes it, Backspace drops the last, Esc cancels.`
      : `${what}: click its ${max} ends; Esc cancels.`);
    const container = this.map.getContainer();
    container.classList.add('picking');
    return new Promise((resolve) => {
      const finish = (result: XY[] | null) => {
        this.cleanup?.();
        this.cleanup = null;
        this.draft(null);
        container.classList.remove('picking');
        resolve(result);
      };
      const close = () => {
        if (this.points.length < min) {
          this.say(`${what}: ${this.points.length} point(s) so far; it needs at least ${min} (Esc cancels).`);
          return;
        }
        finish(this.points);
      };
      const onClick = (ev: L.LeafletMouseEvent) => {
        const p = { x: round(ev.latlng.lng), y: round(ev.latlng.lat) };
        const first = this.points[0];
        if (closeable && first && this.points.length >= min) {
          const a = this.map.latLngToContainerPoint([first.y, first.x]);
          if (a.distanceTo(ev.containerPoint) < 8) return close();
        }
        this.points.push(p);
        this.draft(this.points);
        this.say(`${what}: ${this.points.length} point(s)${closeable ? '; Enter closes it' : ''}.`);
        if (this.points.length === max) close();
      };
      const onKey = (ev: KeyboardEvent) => {
        if (ev.key === 'Escape') {
          this.say(`${what}: cancelled.`);
          finish(null);
        } else if (ev.key === 'Enter' && closeable) {
          ev.preventDefault();
          close();
        } else if (ev.key === 'Backspace' && this.points.length > 0) {
          ev.preventDefault();
          this.points.pop();
          this.draft(this.points);
        }
      };
      this.map.on('click', onClick);
      document.addEventListener('keydown', onKey);
      this.cleanup = () => {
        this.map.off('click', onClick);
        document.removeEventListener('keydown', onKey);
      };
    });
  }
}

/** Draws a wall and asks its height and attenuation; resolves the wall or null. */
export async function drawWall(flow: PointsFlow): Promise<Wall | null> {
  const pts = await flow.start('Wall', 2, 2, false);
  if (!pts) return null;
  const v = await numberFormDialog('wall-dialog', 'New wall', 'The wall spans the floor up to its height; each crossing link loses its attenuation.', [
    { name: 'height', label: 'Height', value: WALL_DEFAULTS.height, min: 0, unit: 'm' },
    { name: 'attenuation', label: 'Attenuation', value: WALL_DEFAULTS.attenuationDb, min: 0, unit: 'dB' },
  ]);
  return v ? { a: pts[0], b: pts[1], height: v.height, attenuationDb: v.attenuation } : null;
}

/** Draws an obstacle's footprint and asks its height range and attenuation; resolves it or null. */
export async function drawObstacle(flow: PointsFlow, name: string): Promise<Obstacle | null> {
  const pts = await flow.start('Obstacle', 3, MAX_OBSTACLE_VERTICES, true);
  if (!pts) return null;
  const v = await numberFormDialog('obstacle-dialog', 'New obstacle', 'A prism (rack, machine) over the drawn footprint, from z_min to z_max.', [
    { name: 'zMin', label: 'Bottom z_min', value: OBSTACLE_DEFAULTS.zMin, unit: 'm' },
    { name: 'zMax', label: 'Top z_max', value: OBSTACLE_DEFAULTS.zMax, unit: 'm' },
    { name: 'attenuation', label: 'Attenuation', value: OBSTACLE_DEFAULTS.attenuationDb, min: 0, unit: 'dB' },
  ]);
  return v ? { footprint: pts, zMin: v.zMin, zMax: v.zMax, attenuationDb: v.attenuation, name } : null;
}

/** Text of the layout summary next to the tools. */
export function layoutSummary(l: Layout): string {
  return `Walls: ${l.walls.length}, obstacles: ${l.obstacles.length}`;
}
