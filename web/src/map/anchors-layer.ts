// Anchors on the map: a marker `anchor-marker` per anchor with its id, label and status (board seen
// recently / stale / no board), draggable to move it after a confirmation (move-confirm). Markers are
// reused across reloads; only added or removed anchors create or drop one. Main thread only.
import * as L from 'leaflet';
import type { Anchor } from '../api/types';
import type { Store } from '../store';
import { deviceHex } from '../api/json';
import { anchorStatus } from '../api/anchor-status';

interface Entry {
  marker: L.Marker;
  anchor: Anchor;
  dragging: boolean;
}

const ll = (x: number, y: number) => L.latLng(y, x);

export class AnchorsLayer {
  readonly group = L.layerGroup();
  private readonly entries = new Map<string, Entry>();

  constructor(
    private readonly store: Store,
    private readonly onMove: (a: Anchor, x: number, y: number, revert: () => void) => void,
  ) {}

  sync(): void {
    const seen = new Set<string>();
    for (const a of this.store.anchors) {
      seen.add(a.id);
      let e = this.entries.get(a.id);
      if (!e) {
        const marker = L.marker(ll(a.x_m, a.y_m), {
          icon: L.divIcon({ className: 'anchor-icon', html: '<span class="tri"></span><span class="label"></span>', iconSize: [16, 16], iconAnchor: [8, 8] }),
          draggable: true,
          keyboard: true,
          autoPan: true,
          zIndexOffset: 500,
        });
        e = { marker, anchor: a, dragging: false };
        const entry = e;
        marker.on('dragstart', () => (entry.dragging = true));
        marker.on('dragend', () => {
          entry.dragging = false;
          const p = marker.getLatLng();
          const from = entry.anchor;
          this.onMove(from, p.lng, p.lat, () => marker.setLatLng(ll(from.x_m, from.y_m)));
        });
        this.entries.set(a.id, e);
        this.group.addLayer(marker);
      }
      e.anchor = a;
      if (!e.dragging) e.marker.setLatLng(ll(a.x_m, a.y_m));
      this.decorate(e);
    }
    for (const [id, e] of this.entries)
      if (!seen.has(id)) {
        this.group.removeLayer(e.marker);
        this.entries.delete(id);
      }
  }

  /** Refreshes the status of every anchor (devices changed). */
  refreshStatus(): void {
    for (const e of this.entries.values()) this.decorate(e);
  }

  private decorate(e: Entry): void {
    const el = e.marker.getElement();
    if (!el) return;
    const a = e.anchor;
    const status = anchorStatus(this.store, a);
    el.setAttribute('data-testid', 'anchor-marker');
    el.setAttribute('data-anchor-id', a.id);
    el.setAttribute('data-status', status);
    el.className = el.className.replace(/\bstatus-\S+/g, '').trim() + ` status-${status}`;
    const board = a.device_id !== '0' ? ` board ${deviceHex(a.device_id)}` : '';
    const text = `Anchor ${a.id}${board}: (${a.x_m.toFixed(2)}, ${a.y_m.toFixed(2)}, ${a.z_m.toFixed(2)}) m, ${status.replace('_', ' ')}; drag to move`;
    el.title = text;
    el.setAttribute('aria-label', text);
    const label = el.querySelector('.label');
    if (label) label.textContent = a.id;
  }

  extent(): L.LatLngBounds | null {
    if (this.store.anchors.length === 0) return null;
    return L.latLngBounds(this.store.anchors.map((a) => ll(a.x_m, a.y_m)));
  }
}
