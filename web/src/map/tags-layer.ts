// Tags on the map: the server estimate (marker `tag-marker`), the tag's own estimate
// (`tag-own-marker`), the 3-sigma (99.73 %, see math/ellipse.ts) confidence ellipse of the server
// estimate, a fading trail, and when the cross-check diverges a red mark and a line to the own
// estimate. Layers are made once per tag and updated in place; update() runs at most once per
// animation frame with the tags that changed. Main thread only.
import * as L from 'leaflet';
import type { Store, TagState } from '../store';
import { covXY, crossCheckShort, deviceHex, deviceShort, estimateXY } from '../api/json';
import { covarianceEllipse, ellipsePoints } from '../math/ellipse';
import { rateText } from '../api/rates';

const TRAIL_SEGMENTS = 4; // opacity steps of the fading trail, oldest first
const SEGMENT_OPACITY = [0.12, 0.25, 0.45, 0.75];

interface TagLayers {
  server: L.Marker;
  serverEl: HTMLElement | null;
  own: L.Marker;
  ownShown: boolean;
  ellipse: L.Polygon;
  trail: L.Polyline[];
  link: L.Polyline;
  shown: boolean;
}

const ll = (x: number, y: number) => L.latLng(y, x);

export class TagsLayer {
  readonly group = L.layerGroup();
  private readonly tags = new Map<string, TagLayers>();

  constructor(
    private readonly store: Store,
    private readonly renderer: L.Renderer,
    private readonly onSelect: (tagId: string) => void,
  ) {}

  update(changed: Iterable<string>): void {
    for (const id of changed) {
      const t = this.store.tags.get(id);
      if (t) this.updateTag(t);
    }
  }

  private make(t: TagState): TagLayers {
    const label = deviceHex(t.id);
    const server = L.marker([0, 0], {
      icon: L.divIcon({ className: 'tag-icon', html: `<span class="dot"></span><span class="label">${deviceShort(t.id)}</span>`, iconSize: [14, 14], iconAnchor: [7, 7] }),
      keyboard: true,
      title: `Tag ${label} (server estimate)`,
      zIndexOffset: 1000,
    });
    server.on('click', () => this.onSelect(t.id));
    // a focused marker gets the map's keypress events: Enter opens the diagnostics too
    server.on('keypress', (ev: L.LeafletEvent) => {
      if ((ev as L.LeafletKeyboardEvent).originalEvent?.key === 'Enter') this.onSelect(t.id);
    });
    const own = L.marker([0, 0], {
      icon: L.divIcon({ className: 'tag-own-icon', html: '<span class="ring"></span>', iconSize: [16, 16], iconAnchor: [8, 8] }),
      zIndexOffset: 1100, // over the server markers' labels
      keyboard: false,
      interactive: false,
      title: `Tag ${label} (own estimate)`,
    });
    const ellipse = L.polygon([], { renderer: this.renderer, color: '#2a7ae2', weight: 1, fillOpacity: 0.12, interactive: false });
    const trail = SEGMENT_OPACITY.map((o) => L.polyline([], { renderer: this.renderer, color: '#2a7ae2', weight: 2, opacity: o, interactive: false }));
    const link = L.polyline([], { renderer: this.renderer, color: '#d7301f', weight: 3, dashArray: '6 4', interactive: false });
    const layers: TagLayers = { server, serverEl: null, own, ownShown: false, ellipse, trail, link, shown: false };
    for (const s of trail) this.group.addLayer(s);
    this.group.addLayer(ellipse);
    this.group.addLayer(link);
    this.tags.set(t.id, layers);
    return layers;
  }

  private updateTag(t: TagState): void {
    const u = t.latest;
    const p = estimateXY(u.server);
    let g = this.tags.get(t.id);
    if (!p) {
      if (g?.shown) {
        this.group.removeLayer(g.server);
        g.shown = false;
      }
      if (g?.ownShown) {
        this.group.removeLayer(g.own);
        g.ownShown = false;
      }
      if (g) {
        g.ellipse.setLatLngs([]);
        g.link.setLatLngs([]);
      }
      return;
    }
    if (!g) g = this.make(t);
    g.server.setLatLng(ll(p.x, p.y));
    if (!g.shown) {
      this.group.addLayer(g.server);
      g.shown = true;
      g.serverEl = g.server.getElement() ?? null;
      g.serverEl?.setAttribute('data-testid', 'tag-marker');
      g.serverEl?.setAttribute('data-tag-id', t.id);
    }
    const cc = crossCheckShort(u.cross_check);
    const el = g.serverEl;
    if (el) {
      el.setAttribute('data-x', p.x.toFixed(3));
      el.setAttribute('data-y', p.y.toFixed(3));
      el.setAttribute('data-crosscheck', cc);
      el.classList.toggle('diverged', cc === 'diverged');
      el.classList.toggle('agree', cc === 'agree');
      el.title = `Tag ${deviceHex(t.id)} at (${p.x.toFixed(2)}, ${p.y.toFixed(2)}) m; cross-check ${cc.replace('_', ' ')}` +
        (cc === 'diverged' ? `, ${u.discrepancy_m.toFixed(2)} m from its own estimate` : '') +
        `; rate ${rateText(u.asked_rate_hz, u.achieved_rate_hz).title.replace(/^A/, 'a')}`;
      el.setAttribute('data-asked-hz', String(u.asked_rate_hz));
      el.setAttribute('data-achieved-hz', String(u.achieved_rate_hz));
    }

    const c = covXY(u.server?.covariance_m2);
    const e = c ? covarianceEllipse(c.xx, c.xy, c.yy) : null;
    g.ellipse.setLatLngs(e ? ellipsePoints(p.x, p.y, e, 24).map(([x, y]) => ll(x, y)) : []);
    g.ellipse.setStyle({ color: cc === 'diverged' ? '#d7301f' : '#2a7ae2' });

    const n = t.trail.length;
    const per = Math.ceil(n / TRAIL_SEGMENTS);
    for (let s = 0; s < TRAIL_SEGMENTS; s++) {
      const from = Math.max(0, n - (TRAIL_SEGMENTS - s) * per);
      const to = Math.min(n, n - (TRAIL_SEGMENTS - s - 1) * per + 1); // one point overlap joins segments
      g.trail[s].setLatLngs(to - from >= 2 ? t.trail.slice(from, to).map(([x, y]) => ll(x, y)) : []);
    }

    const own = estimateXY(u.tag);
    if (own) {
      g.own.setLatLng(ll(own.x, own.y));
      if (!g.ownShown) {
        this.group.addLayer(g.own);
        g.ownShown = true;
        const oe = g.own.getElement();
        oe?.setAttribute('data-testid', 'tag-own-marker');
        oe?.setAttribute('data-tag-id', t.id);
      }
      g.link.setLatLngs(cc === 'diverged' ? [ll(p.x, p.y), ll(own.x, own.y)] : []);
    } else {
      if (g.ownShown) {
        this.group.removeLayer(g.own);
        g.ownShown = false;
      }
      g.link.setLatLngs([]);
    }
  }

  /** Bounding box of the tags' server estimates, for fitting the view. */
  extent(): L.LatLngBounds | null {
    let b: L.LatLngBounds | null = null;
    for (const t of this.store.tags.values()) {
      const p = estimateXY(t.latest.server);
      if (!p) continue;
      b = b ? b.extend(ll(p.x, p.y)) : L.latLngBounds(ll(p.x, p.y), ll(p.x, p.y));
    }
    return b;
  }
}
