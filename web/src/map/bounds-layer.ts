// The site's bounds on the map (sites.proto SiteBounds): the floor polygon as a dashed outline
// (`site-bounds`, an SVG path, so it is in the DOM) and a draggable handle per vertex
// (`bounds-vertex`); dragging one saves the moved polygon through `onEdit`, which reverts the layer
// when the save fails. Main thread only.
import * as L from 'leaflet';
import type { Site } from '../api/types';
import { boundsOf, type XY } from '../math/bounds';

const ll = (p: XY) => L.latLng(p.y, p.x);

export class BoundsLayer {
  readonly group = L.layerGroup();
  private readonly renderer = L.svg({ padding: 0.3 });
  private floor: XY[] = [];
  private poly: L.Polygon | null = null;
  private handles: L.Marker[] = [];
  private draft: L.Polyline | null = null;

  constructor(private readonly onEdit: (floor: XY[]) => void) {}

  /** Shows the bounds of `site` (none: nothing). */
  sync(site: Site | null): void {
    this.show(boundsOf(site?.bounds).floor);
  }

  show(floor: XY[]): void {
    this.floor = floor.map((v) => ({ ...v }));
    if (this.poly) this.group.removeLayer(this.poly);
    for (const m of this.handles) this.group.removeLayer(m);
    this.poly = null;
    this.handles = [];
    if (floor.length < 3) return;
    this.poly = L.polygon(floor.map(ll), {
      renderer: this.renderer,
      className: 'site-bounds',
      color: '#c2410c',
      weight: 2,
      dashArray: '6 4',
      fill: true,
      fillOpacity: 0.04,
      interactive: false,
    });
    this.group.addLayer(this.poly);
    floor.forEach((v, i) => {
      const m = L.marker(ll(v), {
        icon: L.divIcon({ className: 'bounds-vertex', iconSize: [12, 12], iconAnchor: [6, 6] }),
        draggable: true,
        keyboard: true,
        title: `Bounds vertex ${i + 1}: drag to move`,
        zIndexOffset: 300,
      });
      m.on('add', () => {
        const el = m.getElement();
        el?.setAttribute('data-testid', 'bounds-vertex');
        el?.setAttribute('data-index', String(i));
      });
      m.on('drag', () => {
        const p = m.getLatLng();
        const moved = this.floor.map((q, k) => (k === i ? { x: p.lng, y: p.lat } : q));
        this.poly?.setLatLngs(moved.map(ll));
      });
      m.on('dragend', () => {
        const p = m.getLatLng();
        this.onEdit(this.floor.map((q, k) => (k === i ? { x: Math.round(p.lng * 1000) / 1000, y: Math.round(p.lat * 1000) / 1000 } : q)));
      });
      this.handles.push(m);
      this.group.addLayer(m);
    });
  }

  /** The polygon being drawn (dashed, open), or none. */
  showDraft(points: XY[] | null): void {
    if (this.draft) this.group.removeLayer(this.draft);
    this.draft = null;
    if (!points || points.length === 0) return;
    this.draft = L.polyline(points.map(ll), { renderer: this.renderer, className: 'site-bounds-draft', color: '#c2410c', weight: 2, dashArray: '2 4', interactive: false });
    this.group.addLayer(this.draft);
  }

  extent(): L.LatLngBounds | null {
    return this.floor.length >= 3 ? L.latLngBounds(this.floor.map(ll)) : null;
  }
}
