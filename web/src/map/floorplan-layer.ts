// The floor-plan image (GET /v1/sites/{id}/floorplan) placed by the site's scale, origin and rotation
// (math/floorplan.ts) as an SVG overlay whose user units are site metres, so any rotation works.
import * as L from 'leaflet';
import type { ApiClient } from '../api/client';
import type { FloorPlan, Site } from '../api/types';
import { imageBounds, svgMatrix, type Placement } from '../math/floorplan';

const SVG_NS = 'http://www.w3.org/2000/svg';
/** Map pane under the vector overlays (the map view creates it). */
export const FLOORPLAN_PANE = 'floorplan';

export interface LoadedPlan {
  siteId: string;
  url: string;
  width: number;
  height: number;
}

export function placementOf(s: Site): Placement {
  return { scale_px_per_m: s.scale_px_per_m, origin_x_px: s.origin_x_px, origin_y_px: s.origin_y_px, rotation_rad: s.rotation_rad };
}

export function imageSize(url: string): Promise<{ width: number; height: number }> {
  return new Promise((resolve, reject) => {
    const img = new Image();
    img.onload = () => resolve({ width: img.naturalWidth || 1000, height: img.naturalHeight || 1000 });
    img.onerror = () => reject(new Error('the floor plan image cannot be decoded by this browser'));
    img.src = url;
  });
}

export class FloorPlanLayer {
  readonly group = L.layerGroup();
  plan: LoadedPlan | null = null;
  private overlay: L.SVGOverlay | null = null;
  private loadedKey = '';
  private generation = 0;

  constructor(private readonly api: ApiClient) {}

  /** Loads the site's image when the site has one (or it changed) and places it. */
  async sync(site: Site | null): Promise<void> {
    if (!site || !site.floor_plan_mime) {
      this.plan = null;
      this.loadedKey = '';
      this.draw(null);
      return;
    }
    // placement edits (calibration) change updated_at_ms but not the image: keep it unless invalidated
    const key = `${site.id}/${site.floor_plan_mime}/${site.floor_plan_bytes}/${this.generation}`;
    if (key !== this.loadedKey) {
      const fp = await this.api.get<FloorPlan>(`/v1/sites/${site.id}/floorplan`);
      const url = `data:${fp.mime};base64,${fp.image}`;
      const size = await imageSize(url);
      this.plan = { siteId: site.id, url, ...size };
      this.loadedKey = key;
    }
    this.draw(site);
  }

  /** The next sync() fetches the image again (after an upload). */
  invalidate(): void {
    this.generation++;
  }

  private draw(site: Site | null): void {
    if (this.overlay) {
      this.group.removeLayer(this.overlay);
      this.overlay = null;
    }
    if (!site || !this.plan) return;
    const p = placementOf(site);
    const b = imageBounds(p, this.plan.width, this.plan.height);
    const svg = document.createElementNS(SVG_NS, 'svg');
    svg.setAttribute('viewBox', `${b.min.x} ${-b.max.y} ${b.max.x - b.min.x} ${b.max.y - b.min.y}`);
    svg.setAttribute('preserveAspectRatio', 'none');
    svg.setAttribute('data-testid', 'floorplan-layer');
    const img = document.createElementNS(SVG_NS, 'image');
    img.setAttribute('href', this.plan.url);
    img.setAttribute('width', String(this.plan.width));
    img.setAttribute('height', String(this.plan.height));
    img.setAttribute('transform', `matrix(${svgMatrix(p).join(' ')})`);
    img.setAttribute('preserveAspectRatio', 'none');
    svg.append(img);
    this.overlay = L.svgOverlay(svg, L.latLngBounds([b.min.y, b.min.x], [b.max.y, b.max.x]), { interactive: false, opacity: 0.85, pane: FLOORPLAN_PANE });
    this.group.addLayer(this.overlay);
  }

  extent(site: Site | null): L.LatLngBounds | null {
    if (!site || !this.plan) return null;
    const b = imageBounds(placementOf(site), this.plan.width, this.plan.height);
    return L.latLngBounds([b.min.y, b.min.x], [b.max.y, b.max.x]);
  }
}
