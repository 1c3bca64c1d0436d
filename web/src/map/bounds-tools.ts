// Site bounds tools of the map: draw the floor polygon by clicking its vertices (Enter or a click on
// the first vertex closes it, Backspace drops the last one, Esc cancels), set the height range, clear
// the bounds. Each saves with PATCH /v1/sites/{id} and `site.bounds` (docs/api.md); the server
// validates again (its message is shown on a refusal) and the boards get the bounds in a new config.
import type * as L from 'leaflet';
import type { App } from '../app';
import type { Site } from '../api/types';
import { boundsBody, boundsOf, MAX_BOUNDS_VERTICES, polygonProblem, type Bounds, type XY } from '../math/bounds';
import { h } from '../ui/dom';

/** PATCHes the site's bounds (name, scale, origin and rotation as they are). */
export async function saveBounds(app: App, site: Site, b: Bounds): Promise<Site> {
  const problem = polygonProblem(b.floor);
  if (problem) throw new Error(`site bounds: ${problem}`);
  return app.api.patch<Site>(`/v1/sites/${site.id}`, {
    name: site.name,
    scale_px_per_m: site.scale_px_per_m,
    origin_x_px: site.origin_x_px,
    origin_y_px: site.origin_y_px,
    rotation_rad: site.rotation_rad,
    bounds: boundsBody(b),
  });
}

/** Clicks on the map become the polygon's vertices; resolves them, or null when cancelled. */
export class BoundsDrawFlow {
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

  start(): Promise<XY[] | null> {
    this.points = [];
    this.say(`Site bounds: click the corners of the floor (3..${MAX_BOUNDS_VERTICES}); Enter or a click on the first corner closes it, Backspace drops the last, Esc cancels.`);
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
        if (this.points.length < 3) {
          this.say(`Site bounds: ${this.points.length} corner(s) so far; a floor needs at least 3 (Esc cancels).`);
          return;
        }
        finish(this.points);
      };
      const onClick = (ev: L.LeafletMouseEvent) => {
        const p = { x: Math.round(ev.latlng.lng * 1000) / 1000, y: Math.round(ev.latlng.lat * 1000) / 1000 };
        const first = this.points[0];
        if (first && this.points.length >= 3) {
          const a = this.map.latLngToContainerPoint([first.y, first.x]);
          if (a.distanceTo(ev.containerPoint) < 8) return close();
        }
        this.points.push(p);
        this.draft(this.points);
        this.say(`Site bounds: ${this.points.length} corner(s); Enter closes the polygon.`);
        if (this.points.length === MAX_BOUNDS_VERTICES) close();
      };
      const onKey = (ev: KeyboardEvent) => {
        if (ev.key === 'Escape') {
          this.say('Site bounds: drawing cancelled.');
          finish(null);
        } else if (ev.key === 'Enter') {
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

/** The height range dialog: both empty = no height range. Resolves the new bounds or null (cancelled). */
export function heightDialog(current: Bounds): Promise<Bounds | null> {
  return new Promise((resolve) => {
    const field = (id: string, label: string, v: number | undefined) => {
      const input = h('input', { id, testid: id, type: 'number', step: 'any', value: v === undefined ? '' : String(v) });
      return { input, row: h('div', { class: 'field' }, h('label', { for: id }, label), input) };
    };
    const zmin = field('bounds-z-min', 'Lowest tag height z_min (m)', current.z?.min);
    const zmax = field('bounds-z-max', 'Highest tag height z_max (m)', current.z?.max);
    const ok = h('button', { type: 'submit', testid: 'bounds-height-ok' }, 'Apply');
    const cancel = h('button', { type: 'button', testid: 'bounds-height-cancel', class: 'secondary' }, 'Cancel');
    const err = h('p', { class: 'error', role: 'alert', hidden: true });
    const form = h('form', { method: 'dialog' }, h('h2', { id: 'bounds-height-title' }, 'Height range of the site'),
      h('p', {}, 'Fixes outside this height are rejected. Leave both empty for no height range.'), zmin.row, zmax.row, err,
      h('div', { class: 'dialog-buttons' }, cancel, ok));
    const dlg = h('dialog', { testid: 'bounds-height-dialog', 'aria-labelledby': 'bounds-height-title', class: 'dialog' }, form);
    const done = (v: Bounds | null) => {
      dlg.close();
      dlg.remove();
      resolve(v);
    };
    form.addEventListener('submit', (ev) => {
      ev.preventDefault();
      const a = zmin.input.value.trim(), b = zmax.input.value.trim();
      if (a === '' && b === '') return done({ floor: current.floor });
      const lo = Number(a), hi = Number(b);
      const problem = a === '' || b === '' ? 'give both ends, or neither' : !Number.isFinite(lo) || !Number.isFinite(hi) ? 'enter numbers of metres' : lo > hi ? 'z_min is above z_max' : '';
      if (problem) {
        err.textContent = `Height range: ${problem}`;
        err.hidden = false;
        return;
      }
      done({ floor: current.floor, z: { min: lo, max: hi } });
    });
    cancel.addEventListener('click', () => done(null));
    dlg.addEventListener('cancel', (ev) => {
      ev.preventDefault();
      done(null);
    });
    document.body.append(dlg);
    dlg.showModal();
    zmin.input.focus();
  });
}

/** Text of the bounds summary next to the tools. */
export function boundsSummary(site: Site | null): string {
  const b = boundsOf(site?.bounds);
  const floor = b.floor.length ? `${b.floor.length}-corner floor` : 'no floor polygon';
  const z = b.z ? `, height ${b.z.min}…${b.z.max} m` : '';
  return `Site bounds: ${floor}${z}`;
}
