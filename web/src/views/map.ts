// The live site map (#/map): floor plan, metre grid, anchors, tags (server and own estimate, 3-sigma
// ellipse, trail, divergence), the accuracy heatmap, floor-plan upload and calibration, and a side
// panel listing the tags, and the site bounds (floor polygon and height range: draw, drag a corner,
// height, clear), and the site's walls and obstacles (drawn on the map, added and removed here; the
// heatmap counts only the anchors in line of sight of each cell). Leaflet with L.CRS.Simple: 1 map unit = 1 metre, lat = y (up), lng = x.
import * as L from 'leaflet';
import type { App, View } from '../app';
import type { Anchor, AnchorResponse } from '../api/types';
import { crossCheckShort, deviceHex, estimateXY, num } from '../api/json';
import { ApiError, seg } from '../api/client';
import { AnchorsLayer } from '../map/anchors-layer';
import { BoundsLayer } from '../map/bounds-layer';
import { BoundsDrawFlow, boundsSummary, heightDialog, saveBounds } from '../map/bounds-tools';
import { boundsOf, type Bounds } from '../math/bounds';
import { FLOORPLAN_PANE, FloorPlanLayer } from '../map/floorplan-layer';
import { CalibrationFlow, ensureSite, uploadFloorPlan } from '../map/floorplan-tools';
import { GridLayer } from '../map/grid-layer';
import { HEATMAP_PANE, HeatmapLayer } from '../map/heatmap-layer';
import { LayoutLayer } from '../map/layout-layer';
import { drawObstacle, drawWall, layoutSummary, PointsFlow, saveLayout } from '../map/layout-tools';
import { layoutOf } from '../math/layout';
import type { Layout } from '../math/los';
import { rateText } from '../api/rates';
import { TagsLayer } from '../map/tags-layer';
import { dopColour } from '../math/dop';
import { confirmDialog } from '../ui/dialog';
import { clear, h } from '../ui/dom';
import { toast, toastError } from '../ui/toast';

export class MapView implements View {
  readonly el: HTMLElement;
  private readonly mapEl: HTMLElement;
  private map: L.Map | null = null;
  private renderer: L.Renderer | null = null;
  private tags!: TagsLayer;
  private anchors!: AnchorsLayer;
  private grid!: GridLayer;
  private plan!: FloorPlanLayer;
  private heat!: HeatmapLayer;
  private calib: CalibrationFlow | null = null;
  private bounds!: BoundsLayer;
  private boundsDraw: BoundsDrawFlow | null = null;
  private readonly boundsInfo: HTMLElement;
  private layoutLayer!: LayoutLayer;
  private layoutDraw: PointsFlow | null = null;
  private readonly layoutInfo: HTMLElement;
  private readonly layoutList: HTMLElement;
  private fitted = false;
  private visible = false;
  private readonly heatToggle: HTMLInputElement;
  private readonly heightInput: HTMLInputElement;
  private readonly legend: HTMLElement;
  private readonly status: HTMLElement;
  private readonly tagList: HTMLElement;
  private readonly calibrateBtn: HTMLButtonElement;
  private listTimer: ReturnType<typeof setTimeout> | null = null;
  private heightTouched = false;

  constructor(private readonly app: App) {
    this.mapEl = h('div', { testid: 'map', class: 'map', role: 'application', 'aria-label': 'Site map' });
    this.heatToggle = h('input', { type: 'checkbox', id: 'heatmap-toggle', testid: 'heatmap-toggle' });
    this.heightInput = h('input', { type: 'number', id: 'heatmap-height', testid: 'heatmap-height', step: '0.1', value: '1.0', class: 'short' });
    const upload = h('input', { type: 'file', id: 'floorplan-upload', testid: 'floorplan-upload', accept: 'image/png,image/jpeg,image/svg+xml,image/webp' });
    this.calibrateBtn = h('button', { type: 'button', testid: 'floorplan-calibrate', class: 'secondary' }, 'Calibrate floor plan');
    const fit = h('button', { type: 'button', class: 'secondary' }, 'Fit view');
    const drawBounds = h('button', { type: 'button', testid: 'bounds-draw', class: 'secondary' }, 'Draw site bounds');
    const heightBtn = h('button', { type: 'button', testid: 'bounds-height', class: 'secondary' }, 'Height range');
    const clearBounds = h('button', { type: 'button', testid: 'bounds-clear', class: 'secondary' }, 'Clear bounds');
    this.boundsInfo = h('span', { testid: 'bounds-summary', class: 'muted', 'data-vertices': '0' }, boundsSummary(null));
    const drawWallBtn = h('button', { type: 'button', testid: 'wall-draw', class: 'secondary' }, 'Add wall');
    const drawObstacleBtn = h('button', { type: 'button', testid: 'obstacle-draw', class: 'secondary' }, 'Add obstacle');
    this.layoutInfo = h('span', { testid: 'layout-summary', class: 'muted', 'data-walls': '0', 'data-obstacles': '0' }, layoutSummary(layoutOf(null)));
    this.layoutList = h('ul', { testid: 'layout-list', class: 'layout-list', 'aria-label': 'Walls and obstacles' });
    this.status = h('p', { class: 'map-status', role: 'status', 'aria-live': 'polite' });
    this.legend = h('div', { class: 'legend', hidden: true });
    this.tagList = h('ul', { class: 'tag-list', 'aria-label': 'Tags' });
    const toolbar = h('div', { class: 'toolbar' },
      h('label', { class: 'check' }, this.heatToggle, ' Accuracy heatmap'),
      h('label', { for: 'heatmap-height' }, 'Tag height (m)'), this.heightInput,
      h('label', { for: 'floorplan-upload', class: 'file-label' }, 'Floor plan'), upload,
      this.calibrateBtn, fit, drawBounds, heightBtn, clearBounds, this.boundsInfo, drawWallBtn, drawObstacleBtn, this.layoutInfo);
    const side = h('aside', { class: 'side' }, h('h2', {}, 'Tags'), this.tagList, this.legend,
      h('h2', {}, 'Walls and obstacles'), this.layoutList,
      h('p', { class: 'hint' }, 'Drag an anchor to move it (asks first). Click a tag for its diagnostics. ',
        'Ellipses: 99.73 % (3-sigma) region of the server estimate; ring: the tag’s own estimate.'));
    this.el = h('section', { class: 'view view-map' }, toolbar, this.status, h('div', { class: 'map-wrap' }, this.mapEl, side));

    this.heatToggle.addEventListener('change', () => this.syncHeatmap());
    this.heightInput.addEventListener('change', () => {
      this.heightTouched = true;
      this.syncHeatmap();
    });
    upload.addEventListener('change', () => {
      const f = upload.files?.[0];
      if (!f) return;
      this.say(`Uploading ${f.name}…`);
      uploadFloorPlan(this.app, f)
        .then((site) => {
          this.plan?.invalidate();
          this.app.setSite(site);
          this.say(`Floor plan ${f.name} uploaded; calibrate it with two points of known distance.`);
          toast(`Floor plan ${f.name} uploaded`);
        })
        .catch((e) => {
          this.say('');
          toastError(e);
        })
        .finally(() => (upload.value = ''));
    });
    this.calibrateBtn.addEventListener('click', () => {
      if (!this.calib || this.drawing()) return;
      this.calib.start().then((site) => site && this.app.setSite(site)).catch(toastError);
    });
    fit.addEventListener('click', () => this.fit());
    drawBounds.addEventListener('click', () => {
      if (!this.boundsDraw || this.drawing()) return;
      void this.boundsDraw.start().then((floor) => floor && this.changeBounds((b) => ({ floor, z: b.z }), 'Site bounds saved'));
    });
    heightBtn.addEventListener('click', () => {
      void heightDialog(boundsOf(this.app.store.site?.bounds)).then((b) => b && this.changeBounds(() => b, 'Height range saved'));
    });
    clearBounds.addEventListener('click', () => void this.changeBounds(() => ({ floor: [] }), 'Site bounds cleared'));
    drawWallBtn.addEventListener('click', () => {
      if (!this.layoutDraw || this.drawing()) return;
      void drawWall(this.layoutDraw).then((w) => w && this.changeLayout((l) => ({ walls: [...l.walls, w] }), 'Wall added'));
    });
    drawObstacleBtn.addEventListener('click', () => {
      if (!this.layoutDraw || this.drawing()) return;
      const name = `obstacle ${layoutOf(this.app.store.site).obstacles.length + 1}`;
      void drawObstacle(this.layoutDraw, name).then((o) => o && this.changeLayout((l) => ({ obstacles: [...l.obstacles, o] }), 'Obstacle added'));
    });
  }

  /** A drawing flow (bounds, wall, obstacle) or the calibration has the map's clicks. */
  private drawing(): boolean {
    return !!(this.boundsDraw?.active || this.layoutDraw?.active || this.calib?.active);
  }

  /** Saves `change(current layout)` (the lists it returns) as the site's; the map shows the stored result. */
  private async changeLayout(change: (l: Layout) => Partial<Layout>, done: string): Promise<void> {
    try {
      const site = await ensureSite(this.app);
      const saved = await saveLayout(this.app, site, change(layoutOf(site)));
      this.app.setSite(saved);
      this.say(`${done}: ${layoutSummary(layoutOf(saved))}.`);
      toast(done);
    } catch (e) {
      toastError(e);
    }
  }

  private showLayout(): void {
    const l = layoutOf(this.app.store.site);
    this.layoutLayer?.show(l);
    this.layoutInfo.textContent = layoutSummary(l);
    this.layoutInfo.dataset.walls = String(l.walls.length);
    this.layoutInfo.dataset.obstacles = String(l.obstacles.length);
    clear(this.layoutList);
    if (l.walls.length + l.obstacles.length === 0) {
      this.layoutList.append(h('li', { class: 'muted' }, 'none (every anchor counts as line of sight)'));
      return;
    }
    const item = (kind: 'wall' | 'obstacle', i: number, text: string, remove: () => void) => {
      const btn = h('button', { type: 'button', testid: 'layout-remove', class: 'secondary small', title: `Remove this ${kind}` }, 'Remove');
      btn.addEventListener('click', remove);
      return h('li', { testid: 'layout-item', 'data-kind': kind, 'data-index': String(i) }, text, ' ', btn);
    };
    l.walls.forEach((w, i) => this.layoutList.append(item('wall', i,
      `Wall ${i + 1}: (${w.a.x.toFixed(2)}, ${w.a.y.toFixed(2)}) → (${w.b.x.toFixed(2)}, ${w.b.y.toFixed(2)}) m, ${w.height} m, ${w.attenuationDb} dB`,
      () => void this.changeLayout((c) => ({ walls: c.walls.filter((_, k) => k !== i) }), `Wall ${i + 1} removed`))));
    l.obstacles.forEach((o, i) => this.layoutList.append(item('obstacle', i,
      `${o.name || `Obstacle ${i + 1}`}: ${o.footprint.length} corners, z ${o.zMin}…${o.zMax} m, ${o.attenuationDb} dB`,
      () => void this.changeLayout((c) => ({ obstacles: c.obstacles.filter((_, k) => k !== i) }), `${o.name || `Obstacle ${i + 1}`} removed`))));
  }

  /** Saves `change(current bounds)` as the site's bounds; the map shows the stored result. */
  private async changeBounds(change: (b: Bounds) => Bounds, done: string): Promise<void> {
    try {
      const site = await ensureSite(this.app);
      const saved = await saveBounds(this.app, site, change(boundsOf(site.bounds)));
      this.app.setSite(saved);
      this.say(`${done}: ${boundsSummary(saved).replace('Site bounds: ', '')}. The boards get it in a new config.`);
      toast(done);
    } catch (e) {
      this.bounds?.sync(this.app.store.site);  // a refused drag goes back
      toastError(e);
    }
  }

  private showBounds(): void {
    const site = this.app.store.site;
    const b = boundsOf(site?.bounds);
    this.bounds?.sync(site);
    this.boundsInfo.textContent = boundsSummary(site);
    this.boundsInfo.dataset.vertices = String(b.floor.length);
    if (b.z) {
      this.boundsInfo.dataset.zMin = String(b.z.min);
      this.boundsInfo.dataset.zMax = String(b.z.max);
    } else {
      delete this.boundsInfo.dataset.zMin;
      delete this.boundsInfo.dataset.zMax;
    }
  }

  private say(text: string): void {
    this.status.textContent = text;
  }

  private init(): void {
    const map = L.map(this.mapEl, {
      crs: L.CRS.Simple,
      minZoom: -3,
      maxZoom: 7,
      zoomSnap: 0.25,
      zoomDelta: 0.5,
      attributionControl: false,
      keyboard: true,
    });
    this.map = map;
    // floor plan (350) < heatmap (360) < overlayPane with the canvas of grid, ellipses, trails (400) < markers (600)
    map.createPane(FLOORPLAN_PANE).style.zIndex = '350';
    map.createPane(HEATMAP_PANE).style.zIndex = '360';
    this.renderer = L.canvas({ padding: 0.3 });
    const s = this.app.store;
    this.plan = new FloorPlanLayer(this.app.api);
    this.grid = new GridLayer(this.renderer);
    this.heat = new HeatmapLayer();
    this.anchors = new AnchorsLayer(s, (a, x, y, revert) => void this.confirmMove(a, x, y, revert));
    this.tags = new TagsLayer(s, this.renderer, (id) => (location.hash = `#/diagnostics/${encodeURIComponent(id)}`));
    this.bounds = new BoundsLayer((floor) => void this.changeBounds((b) => ({ floor, z: b.z }), 'Site bounds corner moved'));
    this.layoutLayer = new LayoutLayer();
    this.plan.group.addTo(map);
    this.bounds.group.addTo(map);
    this.layoutLayer.group.addTo(map);
    this.grid.group.addTo(map);
    this.anchors.group.addTo(map);
    this.tags.group.addTo(map);
    L.control.scale({ imperial: false, metric: true, maxWidth: 150 }).addTo(map);
    this.calib = new CalibrationFlow(this.app, map, (t) => this.say(t));
    this.boundsDraw = new BoundsDrawFlow(map, (t) => this.say(t), (pts) => this.bounds.showDraft(pts));
    this.layoutDraw = new PointsFlow(map, (t) => this.say(t), (pts) => this.layoutLayer.showDraft(pts));
    map.setView([4, 5], 5);

    s.anchorsChanged.on(() => {
      this.anchors.sync();
      this.syncGrid();
      this.syncHeatmap();
      if (!this.fitted) this.fit();
    });
    s.devicesChanged.on(() => this.anchors.refreshStatus());
    s.settingsChanged.on(() => this.syncHeatmap());
    s.siteChanged.on(() => {
      this.showBounds();
      this.showLayout();
      this.syncHeatmap();
      this.calibrateBtn.disabled = !s.site?.floor_plan_mime;
      this.plan
        .sync(s.site)
        .then(() => {
          this.syncGrid();
          if (s.site?.floor_plan_mime && !this.fitted) this.fit();
        })
        .catch((e) => toast(`floor plan: ${(e as Error).message}`, 'error'));
    });
    s.tagsChanged.on((ids) => {
      this.tags.update(ids);
      this.scheduleList();
    });
    this.calibrateBtn.disabled = !s.site?.floor_plan_mime;
    this.anchors.sync();
    this.tags.update(s.tags.keys());
    void this.plan.sync(s.site).catch(() => undefined);
    this.showBounds();
    this.showLayout();
    this.syncGrid();
  }

  private extent(): L.LatLngBounds | null {
    const parts = [this.anchors.extent(), this.plan.extent(this.app.store.site), this.tags.extent(), this.bounds.extent(), this.layoutLayer.extent()].filter((b): b is L.LatLngBounds => b !== null);
    if (parts.length === 0) return null;
    const b = L.latLngBounds(parts[0].getSouthWest(), parts[0].getNorthEast());
    for (const p of parts.slice(1)) b.extend(p);
    return b;
  }

  private syncGrid(): void {
    const b = this.extent();
    this.grid.cover(b ?? L.latLngBounds([0, 0], [10, 10]));
  }

  private fit(): void {
    const b = this.extent();
    if (!this.map || !b) return;
    this.map.fitBounds(b.pad(0.1), { animate: false });
    this.fitted = true;
  }

  private syncHeatmap(): void {
    if (!this.map) return;
    const s = this.app.store;
    const f = s.filter();
    if (!this.heightTouched && f.mode === 'fixed_height' && f.fixedHeight !== undefined) this.heightInput.value = String(f.fixedHeight);
    if (!this.heatToggle.checked) {
      this.heat.group.remove();
      this.legend.hidden = true;
      return;
    }
    const tagZ = Number(this.heightInput.value);
    if (!Number.isFinite(tagZ)) {
      this.say('Tag height: enter a number of metres.');
      return;
    }
    if (!this.map.hasLayer(this.heat.group)) this.heat.group.addTo(this.map);
    const layout = layoutOf(s.site);
    this.heat.update({ anchors: s.anchors.map((a) => ({ x: a.x_m, y: a.y_m, z: a.z_m })), tagZ, sigma: f.sigma, mode: f.mode, layout });
    this.renderLegend(f.sigma, f.sigmaFromConfig, f.mode, tagZ, layout.walls.length + layout.obstacles.length > 0);
  }

  private renderLegend(sigma: number, fromConfig: boolean, mode: string, tagZ: number, los: boolean): void {
    const g = this.heat.grid;
    clear(this.legend);
    this.legend.hidden = false;
    const swatch = (dop: number, text: string) => {
      const [r, gg, b] = dopColour(dop);
      return h('li', {}, h('span', { class: 'swatch', style: `background: rgb(${r},${gg},${b})` }), text);
    };
    this.legend.append(
      h('h2', {}, 'Expected error'),
      h('p', { class: 'hint' }, `HDOP × σ, σ = ${sigma.toFixed(3)} m ${fromConfig ? '(config filter.range_sigma_m)' : '(default; config has none)'}, `,
        `${mode === 'fixed_height' ? 'fixed height' : '3-D'} solution, tag at ${tagZ.toFixed(2)} m`,
        los ? '; only anchors in line of sight (walls, obstacles) count' : ''),
      h('ul', { class: 'swatches' },
        swatch(1, `≤ ${sigma.toFixed(2)} m (HDOP 1)`),
        swatch(3, `${(3 * sigma).toFixed(2)} m (HDOP 3)`),
        swatch(6, `≥ ${(6 * sigma).toFixed(2)} m (HDOP 6)`),
        swatch(Infinity, 'no fix (degenerate geometry)')),
      h('p', {}, g ? `On this grid: ${g.minFinite.toFixed(2)} … ${g.maxFinite.toFixed(2)} m` : ''),
      h('p', {}, g && los ? `${g.underFourLos} of ${g.cols * g.rows} cells see fewer than 4 anchors in line of sight` : ''),
    );
  }

  private async confirmMove(a: Anchor, x: number, y: number, revert: () => void): Promise<void> {
    const ok = await confirmDialog({
      testid: 'move-confirm',
      title: `Move anchor ${a.id}?`,
      body: `From (${a.x_m.toFixed(2)}, ${a.y_m.toFixed(2)}) m to (${x.toFixed(2)}, ${y.toFixed(2)}) m; height stays ${a.z_m.toFixed(2)} m. The boards get a new config.`,
      yesId: 'move-confirm-yes',
      noId: 'move-confirm-no',
      yesLabel: 'Move',
      noLabel: 'Cancel',
    });
    if (!ok) {
      revert();
      return;
    }
    const nx = Math.round(x * 1000) / 1000, ny = Math.round(y * 1000) / 1000;
    try {
      const r = await this.app.api.patch<AnchorResponse>(`/v1/anchors/${seg(a.id)}`, { x_m: nx, y_m: ny, expected_version: a.version });
      toast(`Anchor ${a.id} moved to (${nx}, ${ny}) m`);
      this.app.ack.watch(num(r.config_revision), `Anchor ${a.id} moved`);
    } catch (e) {
      revert();
      toastError(e);
      if (e instanceof ApiError && e.status === 412) toast('Someone changed this anchor meanwhile; reloaded it.', 'info');
    }
    await this.app.reloadAnchors();
  }

  private scheduleList(): void {
    if (this.listTimer || !this.visible) return;
    this.listTimer = setTimeout(() => {
      this.listTimer = null;
      this.renderList();
    }, 500);
  }

  /** The side panel's tag list; items are kept by tag id so that keyboard focus on a link survives. */
  private renderList(): void {
    const s = this.app.store;
    const ids = [...s.tags.keys()].sort();
    if (ids.length === 0) {
      if (!this.tagList.firstChild) this.tagList.append(h('li', { class: 'muted' }, 'no tag updates yet'));
      return;
    }
    this.tagList.querySelector('li.muted')?.remove();
    for (const id of ids) {
      let item = this.tagItems.get(id);
      if (!item) {
        const pos = h('span'), badge = h('span', { class: 'badge' });
        const rate = h('span', { testid: 'tag-rate', class: 'rate', 'data-tag-id': id });
        const li = h('li', {}, h('a', { href: `#/diagnostics/${encodeURIComponent(id)}`, title: 'Diagnostics of this tag' }, deviceHex(id)), ' ', pos, ' ', badge, ' ', rate);
        item = { li, pos, badge, rate };
        this.tagItems.set(id, item);
        this.tagList.append(li);
      }
      const t = s.tags.get(id)!;
      const p = estimateXY(t.latest.server);
      const cc = crossCheckShort(t.latest.cross_check);
      item.pos.textContent = p ? `(${p.x.toFixed(2)}, ${p.y.toFixed(2)}) m` : 'no fix';
      item.badge.className = `badge cc-${cc}`;
      item.badge.textContent = cc === 'diverged' ? `diverged ${t.latest.discrepancy_m.toFixed(2)} m` : cc.replace('_', ' ');
      const r = rateText(t.latest.asked_rate_hz, t.latest.achieved_rate_hz);
      item.rate.textContent = r.text;
      item.rate.title = r.title;
      item.rate.dataset.askedHz = String(t.latest.asked_rate_hz);
      item.rate.dataset.achievedHz = String(t.latest.achieved_rate_hz);
      item.rate.classList.toggle('short', r.short);
    }
  }
  private readonly tagItems = new Map<string, { li: HTMLElement; pos: HTMLElement; badge: HTMLElement; rate: HTMLElement }>();

  show(): void {
    this.visible = true;
    if (!this.map) this.init();
    requestAnimationFrame(() => {
      this.map?.invalidateSize();
      if (!this.fitted) this.fit();
    });
    this.renderList();
  }

  hide(): void {
    this.visible = false;
  }
}
