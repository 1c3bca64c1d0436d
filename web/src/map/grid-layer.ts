// The metre grid: a line every metre (every 5 m bolder) with labels, over a box that covers the
// anchors, the floor plan and the tags. Rebuilt only when that box grows or shrinks by whole metres.
import * as L from 'leaflet';

export class GridLayer {
  readonly group = L.layerGroup();
  private key = '';

  constructor(private readonly renderer: L.Renderer) {}

  /** Draws the grid over `b` (site metres, lat = y, lng = x) widened to whole metres plus 1 m. */
  cover(b: L.LatLngBounds): void {
    const x0 = Math.floor(b.getWest()) - 1, x1 = Math.ceil(b.getEast()) + 1;
    const y0 = Math.floor(b.getSouth()) - 1, y1 = Math.ceil(b.getNorth()) + 1;
    const key = `${x0},${x1},${y0},${y1}`;
    if (key === this.key) return;
    this.key = key;
    this.group.clearLayers();
    const span = Math.max(x1 - x0, y1 - y0);
    const labelStep = span > 60 ? 10 : span > 25 ? 5 : 1;
    const line = (pts: L.LatLngExpression[], major: boolean) =>
      L.polyline(pts, { renderer: this.renderer, color: major ? '#8a94a6' : '#c9d0db', weight: major ? 1.2 : 0.6, interactive: false });
    for (let x = x0; x <= x1; x++) this.group.addLayer(line([[y0, x], [y1, x]], x % 5 === 0));
    for (let y = y0; y <= y1; y++) this.group.addLayer(line([[y, x0], [y, x1]], y % 5 === 0));
    const label = (lat: number, lng: number, text: string, cls: string) =>
      L.marker([lat, lng], { icon: L.divIcon({ className: `grid-label ${cls}`, html: text, iconSize: [30, 14], iconAnchor: cls === 'gx' ? [15, -2] : [32, 7] }), interactive: false, keyboard: false });
    for (let x = x0; x <= x1; x++) if (x % labelStep === 0) this.group.addLayer(label(y0, x, `${x} m`, 'gx'));
    for (let y = y0; y <= y1; y++) if (y % labelStep === 0) this.group.addLayer(label(y, x0, `${y} m`, 'gy'));
  }
}
