// A calibration result on the site map (the Calibrate page): per anchor its surveyed position (grey
// triangle), the proposed one (dot) joined to it by a line, the horizontal 99.73 % uncertainty
// ellipse of the proposal (`calib-ellipse`), a ring of radius = its residual rms (`calib-residual`)
// and, for an anchor the result flags as moved, the suspected displacement as an arrow
// (`calib-displacement`). Ellipses and rings are drawn `magnify` times their size (centimetres do
// not show on a room-sized map; the legend says the factor); positions and displacements are true
// size. SVG renderer, so every shape is a DOM element with data-testid / data-anchor-id. Main thread only.
import * as L from 'leaflet';
import type { CalibrationAnchor } from '../api/calibration';
import { compareAnchor } from '../api/calibration';
import { ellipsePoints } from '../math/ellipse';

const ll = (x: number, y: number) => L.latLng(y, x);

export class CalibrationLayer {
  readonly group = L.layerGroup();
  private readonly renderer = L.svg({ padding: 0.3 });
  private shapes: Array<{ layer: L.Path | L.Marker; testid: string; anchor: string; extra?: Record<string, string> }> = [];

  /** Draws `anchors` (replacing what was drawn). Call with the layer on a map. */
  show(anchors: CalibrationAnchor[], magnify: number): void {
    this.group.clearLayers();
    this.shapes = [];
    for (const a of anchors) {
      const c = compareAnchor(a);
      const bad = c.suspect || a.flags.includes('no_data');
      const colour = bad ? '#c62828' : a.accepted ? '#2e7d32' : '#1565c0';
      const cur = ll(a.x_m, a.y_m);
      this.add(L.marker(cur, {
        icon: L.divIcon({ className: `calib-anchor${bad ? ' flagged' : ''}`, html: `<span class="tri"></span><span class="label">${escapeHtml(a.anchor_id)}</span>`, iconSize: [16, 16], iconAnchor: [8, 8] }),
        keyboard: false,
        title: `Anchor ${a.anchor_id}: survey (${a.x_m.toFixed(3)}, ${a.y_m.toFixed(3)}) m`,
      }), 'calib-survey-marker', a.anchor_id);
      let at = cur;
      if (a.position_estimated) {
        at = ll(a.proposed_x_m, a.proposed_y_m);
        this.add(L.polyline([cur, at], { renderer: this.renderer, color: colour, weight: 1.5, dashArray: '4 3' }), 'calib-shift', a.anchor_id);
        this.add(L.circleMarker(at, { renderer: this.renderer, radius: 3.5, color: colour, fillColor: colour, fillOpacity: 1, weight: 1 }), 'calib-proposed', a.anchor_id);
        if (c.ellipse) {
          const e = { ...c.ellipse, a: c.ellipse.a * magnify, b: Math.max(c.ellipse.b * magnify, 1e-4) };
          const pts = ellipsePoints(a.proposed_x_m, a.proposed_y_m, e, 48).map(([x, y]) => ll(x, y));
          this.add(L.polygon(pts, { renderer: this.renderer, color: colour, weight: 1.2, fillColor: colour, fillOpacity: 0.12 }), 'calib-ellipse', a.anchor_id, {
            'data-a-m': c.ellipse.a.toFixed(4),
            'data-b-m': c.ellipse.b.toFixed(4),
          });
        }
      }
      if (a.residual_rms_m > 0) {
        this.add(L.circle(at, { renderer: this.renderer, radius: a.residual_rms_m * magnify, color: bad ? '#c62828' : '#ef6c00', weight: 1, fill: false, dashArray: '2 3' }), 'calib-residual', a.anchor_id, {
          'data-residual-m': a.residual_rms_m.toFixed(4),
        });
      }
      if (c.displacement) {
        const to = ll(a.x_m + c.displacement.dx, a.y_m + c.displacement.dy);
        this.add(L.polyline([cur, to], { renderer: this.renderer, color: '#c62828', weight: 2.5 }), 'calib-displacement', a.anchor_id);
        this.add(L.circleMarker(to, { renderer: this.renderer, radius: 4, color: '#c62828', fill: false, weight: 2 }), 'calib-displacement-end', a.anchor_id);
      }
    }
  }

  /** Leaflet creates the elements when the layers are on the map: tag them then. */
  tag(): void {
    for (const s of this.shapes) {
      const el = s.layer.getElement();
      if (!el) continue;
      el.setAttribute('data-testid', s.testid);
      el.setAttribute('data-anchor-id', s.anchor);
      for (const [k, v] of Object.entries(s.extra ?? {})) el.setAttribute(k, v);
    }
  }

  extent(anchors: CalibrationAnchor[]): L.LatLngBounds | null {
    const pts: L.LatLng[] = [];
    for (const a of anchors) {
      pts.push(ll(a.x_m, a.y_m));
      if (a.position_estimated) pts.push(ll(a.proposed_x_m, a.proposed_y_m));
      if (a.has_suspected_displacement) pts.push(ll(a.x_m + a.displacement_x_m, a.y_m + a.displacement_y_m));
    }
    return pts.length ? L.latLngBounds(pts) : null;
  }

  private add(layer: L.Path | L.Marker, testid: string, anchor: string, extra?: Record<string, string>): void {
    this.group.addLayer(layer);
    this.shapes.push({ layer, testid, anchor, extra });
  }
}

function escapeHtml(s: string): string {
  return s.replace(/[&<>"']/g, (ch) => `&#${ch.charCodeAt(0)};`);
}
