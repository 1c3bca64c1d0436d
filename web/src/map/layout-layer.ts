// The site's radio layout on the map (sites.proto Site.walls / obstacles, math/los.ts): each wall a
// thick grey line (SVG path `site-wall`, data-testid "site-wall", data-index, data-height-m), each
// obstacle a hatched-looking filled polygon (`site-obstacle`, data-testid "site-obstacle",
// data-index, data-name) with a tooltip of its height range and attenuation; and the wall or
// obstacle being drawn (dashed). SVG so that they are in the DOM. Main thread only.
import * as L from 'leaflet';
import type { Layout, XY } from '../math/los';

const ll = (p: XY) => L.latLng(p.y, p.x);

export class LayoutLayer {
  readonly group = L.layerGroup();
  private readonly renderer = L.svg({ padding: 0.3 });
  private shapes: L.Path[] = [];
  private draft: L.Polyline | null = null;
  private layout: Layout = { walls: [], obstacles: [] };

  show(layout: Layout): void {
    this.layout = layout;
    for (const s of this.shapes) this.group.removeLayer(s);
    this.shapes = [];
    layout.walls.forEach((w, i) => {
      const line = L.polyline([ll(w.a), ll(w.b)], { renderer: this.renderer, className: 'site-wall', color: '#374151', weight: 5, opacity: 0.85, interactive: true });
      line.bindTooltip(`Wall ${i + 1}: ${w.height} m high, ${w.attenuationDb} dB`, { sticky: true });
      this.tagWhenAdded(line, { testid: 'site-wall', index: String(i), 'height-m': String(w.height) });
      this.shapes.push(line);
      this.group.addLayer(line);
    });
    layout.obstacles.forEach((o, i) => {
      const poly = L.polygon(o.footprint.map(ll), { renderer: this.renderer, className: 'site-obstacle', color: '#7c2d12', weight: 1.5, fillColor: '#a16207', fillOpacity: 0.35, interactive: true });
      poly.bindTooltip(`${o.name || `Obstacle ${i + 1}`}: z ${o.zMin}…${o.zMax} m, ${o.attenuationDb} dB`, { sticky: true });
      this.tagWhenAdded(poly, { testid: 'site-obstacle', index: String(i), name: o.name });
      this.shapes.push(poly);
      this.group.addLayer(poly);
    });
  }

  /** The shape being drawn (dashed, open), or none. */
  showDraft(points: XY[] | null): void {
    if (this.draft) this.group.removeLayer(this.draft);
    this.draft = null;
    if (!points || points.length === 0) return;
    this.draft = L.polyline(points.map(ll), { renderer: this.renderer, className: 'site-layout-draft', color: '#374151', weight: 3, dashArray: '2 4', interactive: false });
    this.group.addLayer(this.draft);
  }

  extent(): L.LatLngBounds | null {
    const pts: XY[] = [...this.layout.walls.flatMap((w) => [w.a, w.b]), ...this.layout.obstacles.flatMap((o) => o.footprint)];
    return pts.length ? L.latLngBounds(pts.map(ll)) : null;
  }

  private tagWhenAdded(path: L.Path, attrs: Record<string, string>): void {
    path.on('add', () => {
      const el = path.getElement();
      if (!el) return;
      el.setAttribute('data-testid', attrs.testid);
      for (const [k, v] of Object.entries(attrs)) if (k !== 'testid') el.setAttribute(`data-${k}`, v);
    });
  }
}
