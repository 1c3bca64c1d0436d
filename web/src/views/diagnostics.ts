// One tag's diagnostics (#/diagnostics/<tag_id>): per-anchor innovation (range residual) and test
// ratio over the last 600 updates (uPlot, from PositionUpdate.measurements), update rate, and losses
// (the stream's dropped_before total, gaps in this tag's updates, reconnects). Redrawn at most 4 times
// a second while shown.
import { rateText } from '../api/rates';
import uPlot from 'uplot';
import type { App, View } from '../app';
import type { Route } from '../router';
import { crossCheckShort, deviceHex, deviceShort } from '../api/json';
import { clear, h } from '../ui/dom';

const COLOURS = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22', '#17becf'];

interface Chart {
  plot: uPlot;
  key: string;
}

export class DiagnosticsView implements View {
  readonly el: HTMLElement;
  private readonly select: HTMLSelectElement;
  private readonly rate: HTMLElement;
  private readonly serverRate: HTMLElement;
  private readonly losses: HTMLElement;
  private readonly summary: HTMLElement;
  private readonly residualBox: HTMLElement;
  private readonly ratioBox: HTMLElement;
  private readonly results: HTMLElement;
  private residual: Chart | null = null;
  private ratio: Chart | null = null;
  private tagId: string | null = null;
  private visible = false;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private readonly resize: ResizeObserver;

  constructor(private readonly app: App) {
    this.select = h('select', { id: 'diag-tag-select', testid: 'diag-tag-select' });
    this.select.addEventListener('change', () => {
      if (this.select.value) location.hash = `#/diagnostics/${encodeURIComponent(this.select.value)}`;
    });
    this.rate = h('span', { testid: 'diag-update-rate' }, '—');
    this.serverRate = h('span', { testid: 'diag-server-rate' }, '—');
    this.losses = h('span', { testid: 'diag-losses' }, '—');
    this.summary = h('p', { class: 'muted' });
    this.residualBox = h('div', { testid: 'diag-residuals-chart', class: 'chart', role: 'img', 'aria-label': 'Range residual per anchor over time' });
    this.ratioBox = h('div', { testid: 'diag-test-ratio-chart', class: 'chart', role: 'img', 'aria-label': 'Test ratio per anchor over time' });
    this.results = h('div', { class: 'table-wrap' });
    this.el = h('section', { class: 'view view-diagnostics' },
      h('div', { class: 'toolbar' }, h('label', { for: 'diag-tag-select' }, 'Tag'), this.select),
      h('dl', { class: 'stats' },
        h('dt', {}, 'Update rate'), h('dd', {}, this.rate),
        h('dt', {}, 'Server: achieved / asked'), h('dd', {}, this.serverRate),
        h('dt', {}, 'Losses'), h('dd', {}, this.losses)),
      this.summary,
      h('h2', {}, 'Range residual (innovation) per anchor, m'), this.residualBox,
      h('h2', {}, 'Test ratio per anchor (> 1: outside the gate)'), this.ratioBox,
      h('h2', {}, 'Measurement results in the window'), this.results);
    this.resize = new ResizeObserver(() => this.fitWidth());
    this.resize.observe(this.residualBox);
    app.store.tagsChanged.on((ids) => {
      if (!this.visible) return;
      if (this.select.options.length !== this.knownTags().length + 1) this.fillSelect();
      if (!this.tagId && this.knownTags().length) {
        // the nav link opens #/diagnostics: show the first tag as soon as one is known
        location.replace(`#/diagnostics/${encodeURIComponent(this.knownTags()[0])}`);
        return;
      }
      if (this.tagId && ids.has(this.tagId) && !this.timer) this.timer = setTimeout(() => { this.timer = null; this.draw(); }, 250);
    });
    app.store.devicesChanged.on(() => this.visible && this.fillSelect());
  }

  private knownTags(): string[] {
    const s = new Set<string>(this.app.store.tags.keys());
    for (const d of this.app.store.devices) if (d.role === 'ROLE_TAG') s.add(d.id);
    return [...s].sort((a, b) => (BigInt(a) < BigInt(b) ? -1 : 1));
  }

  private fillSelect(): void {
    const tags = this.knownTags();
    clear(this.select);
    this.select.append(h('option', { value: '' }, tags.length ? 'choose a tag' : 'no tags yet'));
    for (const id of tags) this.select.append(h('option', { value: id, selected: id === this.tagId }, deviceHex(id)));
    this.select.value = this.tagId && tags.includes(this.tagId) ? this.tagId : '';
  }

  private chart(box: HTMLElement, prev: Chart | null, anchors: string[], title: string, yLabel: string, refLine: number | null): Chart {
    const key = anchors.map((a) => this.anchorLabel(a)).join(',');
    if (prev && prev.key === key) return prev;
    prev?.plot.destroy();
    clear(box);
    const width = Math.max(300, box.clientWidth || 600);
    const opts: uPlot.Options = {
      title,
      width,
      height: 220,
      scales: { x: { time: false } },
      axes: [{ label: 's (0 = newest update)' }, { label: yLabel }],
      series: [{ label: 't (s)' }, ...anchors.map((a, i) => ({ label: `anchor ${this.anchorLabel(a)}`, stroke: COLOURS[i % COLOURS.length], width: 1.5, spanGaps: false, points: { show: false } }))],
      hooks: refLine === null ? {} : {
        draw: [(u: uPlot) => {
          const y = u.valToPos(refLine, 'y', true);
          const ctx = u.ctx;
          ctx.save();
          ctx.strokeStyle = '#d7301f';
          ctx.setLineDash([6, 4]);
          ctx.beginPath();
          ctx.moveTo(u.bbox.left, y);
          ctx.lineTo(u.bbox.left + u.bbox.width, y);
          ctx.stroke();
          ctx.restore();
        }],
      },
    };
    const empty: uPlot.AlignedData = [[], ...anchors.map(() => [])];
    return { plot: new uPlot(opts, empty, box), key };
  }

  /** The survey id of the anchor on board `deviceId` (its short board id after it), else the board id. */
  private anchorLabel(deviceId: string): string {
    const a = this.app.store.anchorByDevice(deviceId);
    return a ? `${a.id} (${deviceShort(deviceId)})` : deviceHex(deviceId);
  }

  private fitWidth(): void {
    const w = Math.max(300, this.residualBox.clientWidth);
    for (const c of [this.residual, this.ratio]) if (c && c.plot.width !== w) c.plot.setSize({ width: w, height: 220 });
  }

  private draw(): void {
    const s = this.app.store;
    const t = this.tagId ? s.tags.get(this.tagId) : undefined;
    const tagRate = this.tagId ? s.stats.tags.get(this.tagId) : undefined;
    this.rate.textContent = tagRate ? `${tagRate.rateHz().toFixed(1)} Hz` : '0 Hz (no updates yet)';
    this.losses.textContent =
      `${s.stats.dropped} updates dropped by the server for this page (all tags), ` +
      `${tagRate ? tagRate.gaps : 0} gaps in this tag's updates` +
      (tagRate && tagRate.gaps ? ` (longest ${tagRate.longestGapS.toFixed(2)} s)` : '') +
      `, ${s.stats.reconnects} reconnects, ${s.stats.malformed} malformed` +
      (s.stats.lastMalformed ? ` (last: ${s.stats.lastMalformed})` : '');
    if (!this.tagId) {
      this.rate.textContent = '—';
      this.serverRate.textContent = '—';
      this.summary.textContent = 'Choose a tag.';
      return;
    }
    if (t) {
      const r = rateText(t.latest.asked_rate_hz, t.latest.achieved_rate_hz);
      this.serverRate.textContent = r.text;
      this.serverRate.title = r.title;
    } else this.serverRate.textContent = '—';
    if (!t) {
      this.summary.textContent = `No updates for ${deviceHex(this.tagId)} since this page opened.`;
      return;
    }
    const cc = crossCheckShort(t.latest.cross_check);
    this.summary.textContent = `${t.diag.length} updates in the window; cross-check ${cc.replace('_', ' ')}` +
      (cc === 'diverged' ? `, ${t.latest.discrepancy_m.toFixed(2)} m (${t.latest.discrepancy_normalised.toFixed(1)} sigma)` : '');
    const anchors = t.diag.anchors();
    this.residual = this.chart(this.residualBox, this.residual, anchors, 'Innovation', 'm', null);
    this.ratio = this.chart(this.ratioBox, this.ratio, anchors, 'Test ratio', 'ratio', 1);
    this.residual.plot.setData(t.diag.series('innovation', anchors) as uPlot.AlignedData);
    this.ratio.plot.setData(t.diag.series('testRatio', anchors) as uPlot.AlignedData);
    this.drawResults(t.diag.resultCounts());
  }

  private drawResults(counts: Map<string, Map<string, number>>): void {
    const kinds = [...new Set([...counts.values()].flatMap((m) => [...m.keys()]))].sort();
    const table = h('table', { class: 'grid-table compact' },
      h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'Anchor'), ...kinds.map((k) => h('th', { scope: 'col' }, k)))),
      h('tbody', {}, ...[...counts.entries()].map(([a, m]) =>
        h('tr', {}, h('th', { scope: 'row' }, this.anchorLabel(a)), ...kinds.map((k) => h('td', { class: 'num' }, String(m.get(k) ?? 0)))))));
    clear(this.results);
    this.results.append(table);
  }

  show(route: Route): void {
    this.visible = true;
    // Links may name the tag in decimal or short hex: the store keys tags by the API's form.
    const id = route.name === 'diagnostics' && route.tagId ? deviceHex(route.tagId) : null;
    this.tagId = id ?? (this.knownTags()[0] ?? null);
    this.fillSelect();
    this.draw();
  }

  hide(): void {
    this.visible = false;
  }
}
