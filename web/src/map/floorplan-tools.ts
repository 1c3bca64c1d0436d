// Floor-plan upload (PUT /v1/sites/{site_id}/floorplan, base64 image) and two-point calibration with a
// known distance (math/floorplan.ts calibrate) that PATCHes the site's scale, origin and rotation.
import type * as L from 'leaflet';
import type { App } from '../app';
import type { Site } from '../api/types';
import { calibrate, fitPlacement, pixelToSite, siteToPixel, type Placement } from '../math/floorplan';
import { numberFormDialog } from '../ui/dialog';
import { imageSize, placementOf } from './floorplan-layer';

const MIMES = ['image/png', 'image/jpeg', 'image/svg+xml', 'image/webp'];
const MAX_BYTES = 32 * 1024 * 1024;

function readDataUrl(file: File): Promise<string> {
  return new Promise((resolve, reject) => {
    const r = new FileReader();
    r.onload = () => resolve(String(r.result));
    r.onerror = () => reject(new Error(`cannot read ${file.name}`));
    r.readAsDataURL(file);
  });
}

export async function ensureSite(app: App): Promise<Site> {
  if (app.store.site) return app.store.site;
  return app.api.post<Site>('/v1/sites', { name: 'site', scale_px_per_m: 100, origin_x_px: 0, origin_y_px: 0, rotation_rad: 0 });
}

export async function saveSitePlacement(app: App, site: Site, p: Placement): Promise<Site> {
  return app.api.patch<Site>(`/v1/sites/${site.id}`, {
    name: site.name,
    scale_px_per_m: p.scale_px_per_m,
    origin_x_px: p.origin_x_px,
    origin_y_px: p.origin_y_px,
    rotation_rad: p.rotation_rad,
  });
}

/** Uploads `file` as the site's floor plan (creating a site when there is none). A site without a
 *  floor plan yet gets a first placement that fits the image over the anchors; calibrate refines it. */
export async function uploadFloorPlan(app: App, file: File): Promise<Site> {
  if (!MIMES.includes(file.type)) throw new Error(`${file.name}: ${file.type || 'unknown type'} is not one of PNG, JPEG, SVG, WebP`);
  if (file.size > MAX_BYTES) throw new Error(`${file.name}: ${(file.size / 1048576).toFixed(1)} MiB is over the 32 MiB limit`);
  const url = await readDataUrl(file);
  const size = await imageSize(url);
  let site = await ensureSite(app);
  if (!site.floor_plan_mime) {
    const xs = app.store.anchors.map((a) => a.x_m), ys = app.store.anchors.map((a) => a.y_m);
    const min = xs.length ? { x: Math.min(...xs) - 1, y: Math.min(...ys) - 1 } : { x: 0, y: 0 };
    const max = xs.length ? { x: Math.max(...xs) + 1, y: Math.max(...ys) + 1 } : { x: 10, y: 10 };
    site = await saveSitePlacement(app, site, fitPlacement(size.width, size.height, min, max));
  }
  const base64 = url.slice(url.indexOf(',') + 1);
  return app.api.put<Site>(`/v1/sites/${site.id}/floorplan`, { mime: file.type, image: base64 });
}

/** Two clicks on the map, then the known distance; resolves the new site or null when cancelled. */
export class CalibrationFlow {
  private points: Array<{ col: number; row: number }> = [];
  private handler: ((ev: L.LeafletMouseEvent) => void) | null = null;
  private keyHandler: ((ev: KeyboardEvent) => void) | null = null;

  constructor(
    private readonly app: App,
    private readonly map: L.Map,
    private readonly say: (text: string) => void,
  ) {}

  get active(): boolean {
    return this.handler !== null;
  }

  start(): Promise<Site | null> {
    const site = this.app.store.site;
    if (!site || !site.floor_plan_mime) return Promise.reject(new Error('upload a floor plan first'));
    const p = placementOf(site);
    this.points = [];
    this.say('Calibration: click the first of two points whose distance you know (Esc cancels).');
    this.map.getContainer().classList.add('picking');
    return new Promise((resolve, reject) => {
      const finish = () => {
        if (this.handler) this.map.off('click', this.handler);
        if (this.keyHandler) document.removeEventListener('keydown', this.keyHandler);
        this.handler = null;
        this.keyHandler = null;
        this.map.getContainer().classList.remove('picking');
      };
      this.keyHandler = (ev) => {
        if (ev.key === 'Escape') {
          finish();
          this.say('Calibration cancelled.');
          resolve(null);
        }
      };
      document.addEventListener('keydown', this.keyHandler);
      this.handler = (ev) => {
        this.points.push(siteToPixel(p, ev.latlng.lng, ev.latlng.lat));
        if (this.points.length === 1) {
          this.say('Calibration: now click the second point.');
          return;
        }
        finish();
        const [p1, p2] = this.points;
        const s1 = pixelToSite(p, p1.col, p1.row), s2 = pixelToSite(p, p2.col, p2.row);
        const bearing = (Math.atan2(s2.y - s1.y, s2.x - s1.x) * 180) / Math.PI;
        void numberFormDialog('calibrate-dialog', 'Calibrate the floor plan',
          'The first point keeps the site coordinates below; the second lies the given distance away in the given direction.',
          [
            { name: 'distance', label: 'Distance between the points', value: Number(Math.hypot(s2.x - s1.x, s2.y - s1.y).toFixed(3)), unit: 'm', min: 0 },
            { name: 'x1', label: 'First point x', value: Number(s1.x.toFixed(3)), unit: 'm' },
            { name: 'y1', label: 'First point y', value: Number(s1.y.toFixed(3)), unit: 'm' },
            { name: 'bearing', label: 'Direction from first to second, from +x towards +y', value: Number(bearing.toFixed(2)), unit: 'degrees' },
          ]).then(async (v) => {
          if (!v) {
            this.say('Calibration cancelled.');
            resolve(null);
            return;
          }
          try {
            const placement = calibrate({ p1, p2, distance_m: v.distance, site1: { x: v.x1, y: v.y1 }, bearing_rad: (v.bearing * Math.PI) / 180 });
            const saved = await saveSitePlacement(this.app, site, placement);
            this.say(`Calibrated: ${placement.scale_px_per_m.toFixed(2)} px/m, rotation ${((placement.rotation_rad * 180) / Math.PI).toFixed(1)}°.`);
            resolve(saved);
          } catch (e) {
            this.say('');
            reject(e);
          }
        });
      };
      this.map.on('click', this.handler);
    });
  }
}
