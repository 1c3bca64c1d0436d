// Render bench of the live map (not part of the app build): the real Store, FrameBatcher and
// TagsLayer on a Leaflet map, fed N tags x R Hz of synthetic PositionUpdates (circles with a
// covariance and an own estimate, every 10th tag diverged) for D seconds. Prints what it measured:
// updates in, frames rendered, time spent in the per-frame update (mean / p95 / max, ms), and the
// animation-frame interval (p95 / max, ms; includes Leaflet's canvas redraw). Query: ?tags=50&hz=10&s=10&min_ms=40
import 'leaflet/dist/leaflet.css';
import '../src/styles.css';
import * as L from 'leaflet';
import { RENDER_MIN_INTERVAL_MS, Store } from '../src/store';
import { FrameBatcher, latestPerTag } from '../src/stream/batch';
import { TagsLayer } from '../src/map/tags-layer';
import type { PositionUpdate } from '../src/api/types';

const q = new URLSearchParams(location.search);

const TAGS = Number(q.get('tags') ?? 50), HZ = Number(q.get('hz') ?? 10), SECONDS = Number(q.get('s') ?? 10);
const MIN_MS = Number(q.get('min_ms') ?? RENDER_MIN_INTERVAL_MS);

const map = L.map('map', { crs: L.CRS.Simple, minZoom: -3, maxZoom: 7, attributionControl: false });
map.fitBounds([[-1, -1], [21, 21]]);
if (q.get('zoom')) map.setView([3, 3], Number(q.get('zoom')));
const store = new Store();
const layer = new TagsLayer(store, L.canvas({ padding: 0.3 }), () => undefined);
layer.group.addTo(map);

const sinkMs: number[] = [];
const perFrame: number[] = [];
const batcher = new FrameBatcher<PositionUpdate>((cb) => requestAnimationFrame(cb), (batch) => {
  const t0 = performance.now();
  layer.update(new Set(latestPerTag(batch).keys()));
  sinkMs.push(performance.now() - t0);
  perFrame.push(batch.length);
}, MIN_MS);

function update(i: number, t: number): PositionUpdate {
  const cx = 2 + (i % 8) * 2.3, cy = 2 + Math.floor(i / 8) * 2.3, r = 0.8, w = 0.6 + (i % 5) * 0.1;
  const x = cx + r * Math.cos(w * t), y = cy + r * Math.sin(w * t);
  const diverged = i % 10 === 0;
  const pos = (dx: number) => ({ x_m: x + dx, y_m: y, z_m: 1 });
  return {
    tag_id: String(1000 + i), t_ns: String(Math.round(t * 1e9)),
    server: { valid: true, position: pos(0), covariance_m2: [0.01, 0.004, 0, 0.006, 0, 0.02] },
    tag: { valid: true, position: pos(diverged ? 0.9 : 0.05), covariance_m2: [0.01, 0, 0, 0.01, 0, 0.02] },
    discrepancy_m: diverged ? 0.9 : 0.05, discrepancy_normalised: diverged ? 6 : 0.3,
    cross_check: diverged ? 'CROSS_CHECK_DIVERGED' : 'CROSS_CHECK_AGREE', diverged_since_ns: '0',
    measurements: [], dropped_before: '0', asked_rate_hz: 10, achieved_rate_hz: 9.8,
  };
}

const frameGaps: number[] = [];
let lastFrame = 0;
let running = true;
const tick = (ts: number) => {
  if (lastFrame) frameGaps.push(ts - lastFrame);
  lastFrame = ts;
  if (running) requestAnimationFrame(tick);
};
requestAnimationFrame(tick);

// Updates arrive spread over each 1/HZ period in 10 ms steps, like a WebSocket delivering them.
const start = performance.now();
let sent = 0;
const timer = setInterval(() => {
  const t = (performance.now() - start) / 1000;
  const due = Math.floor(t * TAGS * HZ);
  while (sent < due) {
    const u = update(sent % TAGS, t);
    store.ingest(u);
    batcher.push(u);
    sent++;
  }
  if (t >= SECONDS) finish();
}, 10);

const pct = (v: number[], p: number) => {
  if (!v.length) return 0;
  const s = [...v].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(p * s.length))];
};
const r2 = (v: number) => Math.round(v * 100) / 100;

function finish(): void {
  clearInterval(timer);
  running = false;
  const elapsed = (performance.now() - start) / 1000;
  const result = {
    tags: TAGS, hz: HZ, min_render_interval_ms: MIN_MS, seconds: r2(elapsed),
    updates_in: sent, updates_per_s: r2(sent / elapsed),
    frames_rendered: sinkMs.length, frames_per_s: r2(sinkMs.length / elapsed),
    updates_per_frame_mean: r2(perFrame.reduce((a, b) => a + b, 0) / Math.max(1, perFrame.length)),
    update_ms_mean: r2(sinkMs.reduce((a, b) => a + b, 0) / Math.max(1, sinkMs.length)),
    update_ms_p95: r2(pct(sinkMs, 0.95)), update_ms_max: r2(Math.max(0, ...sinkMs)),
    frame_interval_ms_p95: r2(pct(frameGaps, 0.95)), frame_interval_ms_max: r2(Math.max(0, ...frameGaps)),
    frames_over_50ms: frameGaps.filter((g) => g > 50).length,
    tag_markers_in_dom: document.querySelectorAll('[data-testid=tag-marker]').length,
    own_markers_in_dom: document.querySelectorAll('[data-testid=tag-own-marker]').length,
    diverged_markers: document.querySelectorAll('[data-testid=tag-marker][data-crosscheck=diverged]').length,
  };
  document.getElementById('result')!.textContent = JSON.stringify(result, null, 1);
  document.body.dataset.done = 'true';
}
