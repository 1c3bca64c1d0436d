// Accuracy heatmap: expected horizontal error HDOP x range sigma (math/dop.ts) over a grid around the
// survey, drawn into a canvas and shown as an image overlay (`heatmap-layer`, data-ready,
// data-max-error-m). LOS-aware: anchors behind a wall or obstacle of the site do not count for a
// cell (math/los.ts); `data-under-four-los` counts the cells seeing fewer than 4 anchors in LOS.
// Recomputed only when the anchors, the layout, the filter settings or the tag height change.
import * as L from 'leaflet';
import { errorGrid, gridAround, gridPixels, type DopMode, type ErrorGrid, type Vec3 } from '../math/dop';
import { EMPTY_LAYOUT, type Layout } from '../math/los';

/** Map pane above the floor plan, under the grid, anchors and tags (the map view creates it). */
export const HEATMAP_PANE = 'heatmap';

export interface HeatmapInput {
  anchors: Vec3[];
  tagZ: number;
  sigma: number;
  mode: DopMode;
  /** The site's walls and obstacles (none: every anchor counts everywhere). */
  layout?: Layout;
}

export class HeatmapLayer {
  readonly group = L.layerGroup();
  private overlay: L.ImageOverlay | null = null;
  private key = '';
  grid: ErrorGrid | null = null;
  input: HeatmapInput | null = null;

  /** Recomputes and redraws when `input` differs from the last one. Returns true when it redrew. */
  update(input: HeatmapInput): boolean {
    const key = JSON.stringify(input);
    if (key === this.key) return false;
    this.key = key;
    this.input = input;
    const spec = gridAround(input.anchors, 2, 160);
    const g = errorGrid(spec, input.anchors, input.tagZ, input.sigma, input.mode, input.layout ?? EMPTY_LAYOUT);
    this.grid = g;
    const canvas = document.createElement('canvas');
    canvas.width = g.cols;
    canvas.height = g.rows;
    const ctx = canvas.getContext('2d');
    if (!ctx) return false;
    ctx.putImageData(new ImageData(gridPixels(g, input.sigma), g.cols, g.rows), 0, 0);
    const url = canvas.toDataURL('image/png');
    const bounds = L.latLngBounds([g.y0, g.x0], [g.y0 + g.rows * g.cell, g.x0 + g.cols * g.cell]);
    if (!this.overlay) {
      this.overlay = L.imageOverlay(url, bounds, { interactive: false, opacity: 0.75, className: 'heatmap-img', pane: HEATMAP_PANE });
      this.overlay.on('load', () => this.markReady());
      this.group.addLayer(this.overlay);
    } else {
      this.overlay.setBounds(bounds);
      this.markNotReady();
      this.overlay.setUrl(url);
    }
    this.tag();
    return true;
  }

  /** Forces the next update() to recompute. */
  invalidate(): void {
    this.key = '';
  }

  private tag(): void {
    const el = this.overlay?.getElement();
    if (!el || !this.grid) return;
    el.setAttribute('data-testid', 'heatmap-layer');
    el.setAttribute('data-max-error-m', this.grid.maxFinite.toFixed(4));
    el.setAttribute('data-min-error-m', this.grid.minFinite.toFixed(4));
    el.setAttribute('data-degenerate-cells', String(this.grid.degenerate));
    el.setAttribute('data-under-four-los', String(this.grid.underFourLos));
    el.setAttribute('data-cells', String(this.grid.cols * this.grid.rows));
    el.setAttribute('alt', `Expected position error, ${this.grid.minFinite.toFixed(2)} to ${this.grid.maxFinite.toFixed(2)} m`);
    if (!el.hasAttribute('data-ready')) el.setAttribute('data-ready', 'false');
  }

  private markNotReady(): void {
    this.overlay?.getElement()?.setAttribute('data-ready', 'false');
  }

  private markReady(): void {
    this.tag();
    this.overlay?.getElement()?.setAttribute('data-ready', 'true');
  }
}
