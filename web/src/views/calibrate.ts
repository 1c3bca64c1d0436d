// The Calibrate page (#/calibrate, issue 13): start a calibration run with the options of
// StartCalibrationRequest, follow its progress (GET /v1/calibration/runs/{id} polled every 500 ms:
// the API has no stream for it), then show every anchor's proposed antenna delay and position
// against today's survey, in a table and on the site map (uncertainty ellipses, residual rings,
// the displacement of an anchor flagged "moved, or wrong survey"), and accept all or the ticked
// anchors (POST .../accept after a confirmation). Nothing changes on the boards before that accept;
// after it the ack panel shows the boards acking the new config revision, as for any survey edit.
// Below the form, the runs uwbd keeps (GET /v1/calibration/runs, newest first, across restarts):
// "Open" shows that run's progress or result here (and a DONE one can be accepted from it; the
// server accepts only the latest run and says so otherwise).
// The server's error messages are shown as they come (calib-error and a toast). Main thread only.
import * as L from 'leaflet';
import type { App, View } from '../app';
import { ApiError, seg } from '../api/client';
import {
  acceptBody,
  compareAnchor,
  flagText,
  frameText,
  isFinished,
  progressFraction,
  progressText,
  runListRows,
  startRequest,
  stateShort,
  type AcceptCalibrationResponse,
  type ListCalibrationRunsResponse,
  type CalibrationAnchor,
  type CalibrationRun,
  type StartCalibrationRequest,
} from '../api/calibration';
import { deviceShort, num } from '../api/json';
import { CalibrationLayer } from '../map/calibration-layer';
import { FLOORPLAN_PANE, FloorPlanLayer } from '../map/floorplan-layer';
import { GridLayer } from '../map/grid-layer';
import { confirmDialog } from '../ui/dialog';
import { clear, h } from '../ui/dom';
import { toast } from '../ui/toast';

const POLL_MS = 500;
const MAGNIFY = [1, 10, 25, 50];

const cm = (m: number) => (m * 100).toFixed(1);
const signed = (v: number, digits = 0) => (v > 0 ? '+' : '') + v.toFixed(digits);

export class CalibrateView implements View {
  readonly el: HTMLElement;
  private readonly rounds: HTMLInputElement;
  private readonly delays: HTMLInputElement;
  private readonly selfSurvey: HTMLInputElement;
  private readonly origin: HTMLSelectElement;
  private readonly plusX: HTMLSelectElement;
  private readonly plusY: HTMLSelectElement;
  private readonly threeD: HTMLInputElement;
  private readonly alignToSurvey: HTMLInputElement;
  private readonly timeout: HTMLInputElement;
  private readonly initiators: HTMLElement;
  private readonly startBtn: HTMLButtonElement;
  private readonly errorEl: HTMLElement;
  private readonly progressEl: HTMLElement;
  private readonly progressBar: HTMLProgressElement;
  private readonly progressText: HTMLElement;
  private readonly resultEl: HTMLElement;
  private readonly runsEl: HTMLElement;
  private runsKey = '';
  /** The newest kept run (the only one uwbd accepts), from the list; 0 until listed. */
  private latestRunId = 0;
  private readonly mapEl: HTMLElement;
  private readonly magnify: HTMLSelectElement;
  private map: L.Map | null = null;
  private layer: CalibrationLayer | null = null;
  private grid: GridLayer | null = null;
  private plan: FloorPlanLayer | null = null;
  private run: CalibrationRun | null = null;
  /** The request this page started the shown run with (the run's JSON does not repeat it). */
  private request: StartCalibrationRequest | null = null;
  private readonly chosen = new Set<string>();
  private timer: ReturnType<typeof setTimeout> | null = null;
  private visible = false;
  private busy = false;
  private fittedRun = 0;
  private anchorKey = '';

  constructor(private readonly app: App) {
    this.rounds = h('input', { type: 'number', id: 'calib-rounds', testid: 'calib-rounds', min: '1', max: '1000', step: '1', value: '10', class: 'short' });
    this.delays = h('input', { type: 'checkbox', id: 'calib-delays', testid: 'calib-delays', checked: true });
    this.selfSurvey = h('input', { type: 'checkbox', id: 'calib-self-survey', testid: 'calib-self-survey' });
    this.origin = h('select', { id: 'calib-origin', testid: 'calib-origin' });
    this.plusX = h('select', { id: 'calib-plus-x', testid: 'calib-plus-x' });
    this.plusY = h('select', { id: 'calib-plus-y', testid: 'calib-plus-y' });
    this.threeD = h('input', { type: 'checkbox', id: 'calib-three-d', testid: 'calib-three-d' });
    this.alignToSurvey = h('input', { type: 'checkbox', id: 'calib-align', testid: 'calib-align', checked: true });
    this.timeout = h('input', { type: 'number', id: 'calib-timeout', testid: 'calib-timeout', min: '0', step: '1', placeholder: 'auto', class: 'short' });
    this.initiators = h('span', { class: 'calib-initiators', role: 'group', 'aria-label': 'Initiating anchors' });
    this.startBtn = h('button', { type: 'button', testid: 'calib-start' }, 'Start calibration run');
    this.errorEl = h('div', { testid: 'calib-error', class: 'problems', role: 'alert', hidden: true });
    this.progressBar = h('progress', { max: '1', value: '0', 'aria-label': 'Calibration run progress' });
    this.progressText = h('span', { class: 'calib-progress-text' }, 'No calibration run yet.');
    this.progressEl = h('div', { testid: 'calib-progress', class: 'calib-progress', role: 'status', 'aria-live': 'polite', 'data-state': 'none' },
      this.progressBar, ' ', this.progressText);
    this.resultEl = h('section', { class: 'calib-result', 'aria-label': 'Calibration result' });
    this.runsEl = h('section', { testid: 'calib-runs', class: 'calib-runs', 'aria-label': 'Kept calibration runs' });
    this.mapEl = h('div', { testid: 'calib-map', class: 'map calib-map', role: 'img', 'aria-label': 'Calibration result on the site map' });
    this.magnify = h('select', { id: 'calib-magnify', testid: 'calib-magnify' },
      ...MAGNIFY.map((m) => h('option', { value: String(m), selected: m === 10 }, `×${m}`)));

    const frame = h('fieldset', { class: 'calib-frame' },
      h('legend', {}, 'Self-survey frame'),
      h('label', { for: 'calib-origin' }, 'Origin'), this.origin,
      h('label', { for: 'calib-plus-x' }, '+x'), this.plusX,
      h('label', { for: 'calib-plus-y' }, '+y side'), this.plusY,
      h('label', { class: 'check' }, this.threeD, ' 3-D (solve heights)'),
      h('label', { class: 'check' }, this.alignToSurvey, ' Align to today’s survey'));
    const form = h('div', { class: 'toolbar calib-form' },
      h('label', { class: 'check' }, this.delays, ' Antenna delays'),
      h('label', { class: 'check' }, this.selfSurvey, ' Self-survey (positions)'),
      h('label', { for: 'calib-rounds' }, 'Rounds'), this.rounds,
      h('label', { for: 'calib-timeout' }, 'Timeout (s)'), this.timeout,
      h('span', {}, 'Initiators: '), this.initiators,
      frame,
      this.startBtn);
    const mapSide = h('aside', { class: 'side' },
      h('h2', {}, 'On the map'),
      h('ul', { class: 'calib-legend' },
        h('li', {}, '▲ grey: the surveyed position (today)'),
        h('li', {}, '● blue: proposed position, dashed line from the survey'),
        h('li', {}, 'Ellipse: 99.73 % (3-sigma) region of the proposed position'),
        h('li', {}, 'Orange dashed ring: the anchor’s residual rms'),
        h('li', {}, 'Red: flagged (moved, or wrong survey; no data); red arrow: the suspected displacement (true size)'),
        h('li', {}, 'Green: accepted')),
      h('label', { for: 'calib-magnify' }, 'Ellipses and rings drawn '), this.magnify, h('span', { class: 'muted' }, ' their size'));
    this.el = h('section', { class: 'view view-calibrate' },
      h('p', { class: 'hint' }, 'A run makes the anchors range each other for a few seconds (tags keep ranging), then proposes antenna delays ',
        'and/or positions. Nothing changes on the boards until you accept; an accept is a survey edit with history and a new config revision.'),
      form, this.errorEl, this.progressEl, this.resultEl,
      h('div', { class: 'map-wrap' }, this.mapEl, mapSide), this.runsEl);

    this.startBtn.addEventListener('click', () => void this.start());
    this.selfSurvey.addEventListener('change', () => this.syncForm());
    this.magnify.addEventListener('change', () => this.drawMap());
    app.store.anchorsChanged.on(() => this.syncAnchors());
    app.store.siteChanged.on(() => this.plan?.sync(app.store.site).then(() => this.syncGrid()).catch(() => undefined));
    this.syncAnchors();
  }

  show(): void {
    this.visible = true;
    if (!this.map) this.initMap();
    requestAnimationFrame(() => this.map?.invalidateSize());
    void this.refresh(0, true);  // the latest run, also one started elsewhere (uwbctl calibrate)
    void this.loadRuns();
  }

  hide(): void {
    this.visible = false;
    this.stopPoll();
  }

  // ---- form ----

  /** The anchor choices follow the survey; ticks and selections are kept by id. */
  private syncAnchors(): void {
    const ids = this.app.store.anchors.map((a) => a.id);
    const key = ids.join('\n');
    if (key === this.anchorKey) return;
    this.anchorKey = key;
    const ticked = new Set([...this.initiators.querySelectorAll<HTMLInputElement>('input:checked')].map((i) => i.value));
    const fresh = this.initiators.childElementCount === 0;
    clear(this.initiators);
    for (const id of ids) {
      const box = h('input', { type: 'checkbox', value: id, testid: 'calib-initiator', 'data-anchor-id': id, checked: fresh || ticked.has(id) });
      this.initiators.append(h('label', { class: 'check' }, box, ` ${id}`));
    }
    const fill = (sel: HTMLSelectElement, optional: boolean, pick: number) => {
      const before = sel.value;
      clear(sel);
      if (optional) sel.append(h('option', { value: '' }, '(none)'));
      for (const id of ids) sel.append(h('option', { value: id }, id));
      sel.value = ids.includes(before) ? before : optional && pick < 0 ? '' : ids[Math.min(Math.max(pick, 0), ids.length - 1)] ?? '';
    };
    fill(this.origin, false, 0);
    fill(this.plusX, false, 1);
    fill(this.plusY, true, 2);
    this.syncForm();
  }

  private syncForm(): void {
    const on = this.selfSurvey.checked;
    for (const el of [this.origin, this.plusX, this.plusY, this.threeD, this.alignToSurvey]) el.disabled = !on;
  }

  private formRequest(): StartCalibrationRequest | string {
    const boxes = [...this.initiators.querySelectorAll<HTMLInputElement>('input[type=checkbox]')];
    return startRequest({
      rounds: this.rounds.value,
      initiators: boxes.filter((b) => b.checked).map((b) => b.value),
      allAnchors: boxes.map((b) => b.value),
      delays: this.delays.checked,
      selfSurvey: this.selfSurvey.checked,
      origin: this.origin.value,
      plusX: this.plusX.value,
      plusY: this.plusY.value,
      threeD: this.threeD.checked,
      alignToSurvey: this.alignToSurvey.checked,
      timeoutS: this.timeout.value,
    });
  }

  private async start(): Promise<void> {
    const req = this.formRequest();
    if (typeof req === 'string') return this.showError(req);
    this.showError('');
    this.startBtn.disabled = true;
    try {
      const run = await this.app.api.post<CalibrationRun>('/v1/calibration/runs', req);
      this.request = req;
      this.chosen.clear();
      this.setRun(run);
      toast(`Calibration run ${run.run_id} started`);
    } catch (e) {
      this.showError(e);
      this.startBtn.disabled = false;
      // Refused because another run is not finished: show and follow that one.
      if (e instanceof ApiError && e.status === 412) void this.refresh(0, true);
    }
  }

  private showError(e: unknown): void {
    const text = e instanceof Error ? e.message : String(e ?? '');
    this.errorEl.textContent = text;
    this.errorEl.hidden = text === '';
    if (text && e instanceof Error) toast(text, 'error');
  }

  // ---- the run ----

  /** GET the run (0 = the latest); polls again while it is not finished and the page is shown. */
  private async refresh(runId: number, quietNotFound = false): Promise<void> {
    this.stopPoll();
    try {
      const run = await this.app.api.get<CalibrationRun>(`/v1/calibration/runs/${runId}`);
      this.setRun(run);
    } catch (e) {
      if (e instanceof ApiError && e.status === 404 && quietNotFound && runId === 0) {
        this.progressText.textContent = 'No calibration run yet.';
        return;
      }
      this.showError(e);
      // Keep following a run that is going (a passing network error); give up on an unknown one.
      if (this.run && !isFinished(this.run.state) && !(e instanceof ApiError && e.status === 404)) this.schedule(this.run.run_id);
    }
  }

  private schedule(runId: number): void {
    if (!this.visible) return;
    this.timer = setTimeout(() => void this.refresh(runId), POLL_MS);
  }

  private stopPoll(): void {
    if (this.timer) clearTimeout(this.timer);
    this.timer = null;
  }

  private setRun(run: CalibrationRun): void {
    const changedRun = this.run?.run_id !== run.run_id;
    if (changedRun) this.chosen.clear();
    this.run = run;
    const finished = isFinished(run.state);
    this.progressEl.dataset.state = stateShort(run.state);
    this.progressEl.dataset.runId = String(run.run_id);
    this.progressEl.dataset.pairsHeard = String(num(run.pairs_heard));
    this.progressEl.dataset.pairsExpected = String(num(run.pairs_expected));
    this.progressBar.value = progressFraction(run);
    this.progressText.textContent = progressText(run);
    this.startBtn.disabled = !finished;
    if (run.state === 'CALIBRATION_STATE_FAILED') this.showError(`calibration run ${run.run_id} failed: ${run.message}`);
    this.renderResult();
    this.drawMap();
    if (!finished) this.schedule(run.run_id);
    // The list follows the shown run's state and acceptance (a new run, finished, accepted).
    const key = `${run.run_id}:${run.state}:${(run.anchors ?? []).filter((a) => a.accepted).length}`;
    if (key !== this.runsKey) {
      this.runsKey = key;
      void this.loadRuns();
    }
  }

  // ---- kept runs ----

  /** GET /v1/calibration/runs and draw the list; a failure shows in the list, not as a toast. */
  private async loadRuns(): Promise<void> {
    try {
      const r = await this.app.api.get<ListCalibrationRunsResponse>('/v1/calibration/runs?limit=20');
      this.renderRuns(r.runs ?? []);
    } catch (e) {
      clear(this.runsEl);
      this.runsEl.append(h('h2', {}, 'Earlier runs'), h('p', { class: 'problems' }, `runs not listed: ${e instanceof Error ? e.message : String(e)}`));
    }
  }

  private renderRuns(runs: CalibrationRun[]): void {
    clear(this.runsEl);
    this.runsEl.append(h('h2', {}, 'Earlier runs'));
    const rows = runListRows(runs);
    const latest = rows[0]?.runId ?? 0;
    if (latest !== this.latestRunId) {
      this.latestRunId = latest;
      this.renderResult();
    }
    if (rows.length === 0) {
      this.runsEl.append(h('p', { class: 'muted' }, 'No calibration run kept yet.'));
      return;
    }
    const head = ['Run', 'State', 'Started', 'Who', 'Anchors', 'Acceptable', 'Accepted', 'Message', ''];
    const tbody = h('tbody');
    for (const r of rows) {
      const open = h('button', { type: 'button', class: 'secondary', testid: 'calib-run-open', 'data-run-id': String(r.runId) },
        r.canAccept ? 'Open (accept)' : 'Open');
      open.addEventListener('click', () => {
        this.request = null;  // not started here: the frame note says so
        void this.refresh(r.runId);
      });
      const shown = this.run?.run_id === r.runId;
      tbody.append(h('tr', { testid: 'calib-run-row', 'data-run-id': String(r.runId), 'data-state': r.state,
        'data-can-accept': String(r.canAccept), class: shown ? 'row-selected' : undefined },
      h('th', { scope: 'row' }, String(r.runId)), h('td', {}, r.state), h('td', {}, r.started), h('td', {}, r.who),
      h('td', { class: 'num' }, String(r.anchors)), h('td', { class: 'num' }, String(r.acceptable)),
      h('td', { class: 'num' }, String(r.accepted)), h('td', { class: 'small' }, r.message), h('td', {}, open)));
    }
    this.runsEl.append(h('div', { class: 'table-wrap' },
      h('table', { testid: 'calib-runs-table', class: 'grid-table' },
        h('caption', {}, 'The runs uwbd keeps (the newest 50, across restarts), newest first. Only the latest can be accepted.'),
        h('thead', {}, h('tr', {}, ...head.map((t) => h('th', { scope: 'col' }, t)))), tbody)));
  }

  private renderResult(): void {
    clear(this.resultEl);
    const run = this.run;
    if (!run || run.state !== 'CALIBRATION_STATE_DONE') return;
    const anchors = run.anchors ?? [];
    const positions = anchors.some((a) => a.position_estimated);
    const summary = h('p', { testid: 'calib-summary', 'data-complete': String(run.complete) },
      (run.complete ? 'Complete: every anchor estimated, nothing rejected or suspect.' : 'Not complete: see the flags.') +
        ((run.problems ?? []).length ? ` The solver's ${(run.problems ?? []).length} remark(s):` : ''));
    this.resultEl.append(h('h2', {}, `Result of run ${run.run_id}`), summary);
    if ((run.problems ?? []).length) {
      this.resultEl.append(h('ul', { testid: 'calib-problems', class: 'problems' }, ...(run.problems ?? []).map((p) => h('li', {}, p))));
    }
    if (positions) {
      if (run.frame && run.frame.startsWith("the survey's")) {
        this.resultEl.append(h('p', { testid: 'calib-frame-note', class: 'hint' },
          `Proposed positions are in ${run.frame} frame: an anchor that does not fit shows its displacement.`));
      } else {
        const frame = this.request && this.request.self_survey ? frameText(this.request) : 'the frame the run was started with';
        this.resultEl.append(h('p', { testid: 'calib-frame-note', class: 'hint' },
          `Proposed positions are in the self-survey frame (${frame}), not necessarily today's survey frame; `,
          'accepting some anchors only mixes the two frames.'));
      }
    }
    const head = ['Accept', 'Anchor', 'Board', 'Delay now', 'Proposed', 'Δ (ticks)', '± σ', 'Position now (m)', 'Proposed (m)', 'Δ (cm)', 'σ x, y (cm)', 'Pairs', 'Residual rms / max (cm)', 'Flags', 'State'];
    const tbody = h('tbody');
    for (const a of anchors) tbody.append(this.row(a));
    const table = h('table', { testid: 'calib-table', class: 'grid-table', 'data-run-id': String(run.run_id) },
      h('caption', {}, 'Proposed against today’s survey (site frame, metres; delays in DW3000 ticks of 15.65 ps).'),
      h('thead', {}, h('tr', {}, ...head.map((t) => h('th', { scope: 'col' }, t)))), tbody);
    const acceptSel = h('button', { type: 'button', testid: 'calib-accept' }, 'Accept ticked');
    const acceptAll = h('button', { type: 'button', testid: 'calib-accept-all', class: 'secondary' }, 'Accept all acceptable');
    const open = anchors.filter((a) => a.acceptable && !a.accepted);
    // uwbd accepts only its latest run: an older one opened from the list is shown read-only.
    const older = this.latestRunId !== 0 && run.run_id !== this.latestRunId;
    acceptAll.disabled = open.length === 0 || older;
    acceptSel.disabled = this.chosen.size === 0 || older;
    tbody.addEventListener('change', () => (acceptSel.disabled = this.chosen.size === 0 || this.busy || older));
    acceptSel.addEventListener('click', () => void this.accept([...this.chosen]));
    acceptAll.addEventListener('click', () => void this.accept(open.map((a) => a.anchor_id)));
    const accepted = anchors.filter((a) => a.accepted).map((a) => a.anchor_id);
    this.resultEl.append(h('div', { class: 'table-wrap' }, table),
      h('div', { class: 'toolbar' }, acceptSel, acceptAll,
        older ? h('span', { testid: 'calib-older', class: 'muted' }, `Run ${run.run_id} is not the latest (${this.latestRunId}): uwbd accepts only the latest run. `) : null,
        accepted.length
          ? h('span', { testid: 'calib-accepted', 'data-revision': String(num(run.accepted_revision)), 'data-anchors': accepted.join(',') },
            `Accepted ${accepted.join(', ')} in config revision ${num(run.accepted_revision)}.`)
          : h('span', { class: 'muted' }, 'Nothing accepted yet: the boards still run today’s survey.')));
  }

  private row(a: CalibrationAnchor): HTMLTableRowElement {
    const c = compareAnchor(a);
    const box = h('input', { type: 'checkbox', testid: 'calib-accept-check', 'data-anchor-id': a.anchor_id, 'aria-label': `Accept anchor ${a.anchor_id}`,
      checked: this.chosen.has(a.anchor_id), disabled: !a.acceptable || a.accepted });
    box.addEventListener('change', () => (box.checked ? this.chosen.add(a.anchor_id) : this.chosen.delete(a.anchor_id)));
    const td = (text: string, attrs: Record<string, string> = {}, cls = 'num') => h('td', { class: cls, ...attrs }, text);
    const pos = (x: number, y: number, z: number) => `${x.toFixed(3)}, ${y.toFixed(3)}, ${z.toFixed(3)}`;
    const flags = h('td', { testid: 'calib-flags', 'data-flags': c.flags.join(',') },
      ...c.flags.map((f) => h('span', { class: `badge flag-${f === 'suspect_position' || f === 'no_data' ? 'bad' : 'warn'}`, title: f }, flagText(f), ' ')),
      a.note ? h('div', { class: 'muted small' }, a.note) : null);
    const state = a.accepted ? 'accepted' : a.acceptable ? 'acceptable' : 'not acceptable';
    return h('tr', {
      testid: 'calib-row', 'data-anchor-id': a.anchor_id, 'data-acceptable': String(a.acceptable), 'data-accepted': String(a.accepted),
      'data-suspect': String(c.suspect), class: c.suspect ? 'row-bad' : a.accepted ? 'row-ok' : undefined,
    },
    h('td', {}, box),
    h('th', { scope: 'row' }, a.anchor_id),
    td(deviceShort(a.device_id), {}, ''),
    td(String(num(a.antenna_delay_ticks)), { 'data-testid': 'calib-delay-current' }),
    td(a.delay_estimated ? String(num(a.proposed_delay_ticks)) : '—', { 'data-testid': 'calib-delay-proposed', 'data-value': String(num(a.proposed_delay_ticks)) }),
    td(c.delayDelta === null ? '—' : signed(c.delayDelta)),
    td(a.delay_estimated ? num(a.delay_sigma_ticks).toFixed(1) : '—'),
    td(pos(a.x_m, a.y_m, a.z_m), { 'data-testid': 'calib-pos-current' }),
    td(a.position_estimated ? pos(a.proposed_x_m, a.proposed_y_m, a.proposed_z_m) : '— (survey kept)', { 'data-testid': 'calib-pos-proposed' }),
    td(c.positionDelta ? `${signed(c.positionDelta.dx * 100, 1)}, ${signed(c.positionDelta.dy * 100, 1)}, ${signed(c.positionDelta.dz * 100, 1)}` : c.displacement ? `moved? ${signed(c.displacement.dx * 100, 1)}, ${signed(c.displacement.dy * 100, 1)}` : '—'),
    td(a.position_estimated ? `${cm(a.sigma_x_m)}, ${cm(a.sigma_y_m)}` : '—'),
    td(`${num(a.pairs)}${num(a.rejected_pairs) ? ` (${num(a.rejected_pairs)} rejected)` : ''}`),
    td(`${cm(a.residual_rms_m)} / ${cm(a.max_abs_residual_m)}`),
    flags,
    td(state, {}, ''));
  }

  private async accept(ids: string[]): Promise<void> {
    const run = this.run;
    if (!run || this.busy) return;
    const body = acceptBody(run, ids);
    if (!body) return this.showError('tick the anchors to accept first');
    const what = (run.anchors ?? []).filter((a) => ids.includes(a.anchor_id)).map((a) => {
      const parts: string[] = [];
      if (a.delay_estimated) parts.push(`delay ${num(a.antenna_delay_ticks)} → ${num(a.proposed_delay_ticks)}`);
      if (a.position_estimated) parts.push(`position → (${a.proposed_x_m.toFixed(3)}, ${a.proposed_y_m.toFixed(3)}, ${a.proposed_z_m.toFixed(3)})`);
      return h('li', {}, `Anchor ${a.anchor_id}: ${parts.join(', ') || 'unchanged'}`);
    });
    const ok = await confirmDialog({
      testid: 'calib-accept-confirm', yesId: 'calib-accept-yes', noId: 'calib-accept-no', yesLabel: 'Accept', noLabel: 'Cancel',
      title: `Accept calibration run ${run.run_id} for ${ids.length} anchor(s)?`,
      body: h('div', {}, h('ul', {}, ...what), h('p', {}, 'One survey edit (with history) and one new config revision for the boards.')),
    });
    if (!ok) return;
    this.busy = true;
    this.showError('');
    try {
      const r = await this.app.api.post<AcceptCalibrationResponse>(`/v1/calibration/runs/${seg(String(run.run_id))}/accept`, body);
      const names = r.accepted ?? ids;
      this.app.ack.watch(num(r.config_revision), `Calibration run ${run.run_id} accepted: anchor ${names.join(', ')}`);
      toast(`Accepted anchor ${names.join(', ')} (config revision ${num(r.config_revision)})`);
      for (const id of names) this.chosen.delete(id);
      await this.app.reloadAnchors();
    } catch (e) {
      this.showError(e);
    } finally {
      this.busy = false;
      await this.refresh(run.run_id);
    }
  }

  // ---- map ----

  private initMap(): void {
    const map = L.map(this.mapEl, { crs: L.CRS.Simple, minZoom: -3, maxZoom: 8, zoomSnap: 0.25, zoomDelta: 0.5, attributionControl: false });
    this.map = map;
    map.createPane(FLOORPLAN_PANE).style.zIndex = '350';
    this.plan = new FloorPlanLayer(this.app.api);
    this.grid = new GridLayer(L.canvas({ padding: 0.3 }));
    this.layer = new CalibrationLayer();
    this.plan.group.addTo(map);
    this.grid.group.addTo(map);
    this.layer.group.addTo(map);
    L.control.scale({ imperial: false, metric: true, maxWidth: 150 }).addTo(map);
    map.setView([4, 5], 5);
    void this.plan.sync(this.app.store.site).then(() => this.syncGrid()).catch(() => undefined);
    this.syncGrid();
  }

  private syncGrid(): void {
    const anchors = this.run?.anchors ?? [];
    const ext = this.layer?.extent(anchors) ?? (this.app.store.anchors.length
      ? L.latLngBounds(this.app.store.anchors.map((a) => L.latLng(a.y_m, a.x_m))) : null);
    const planExt = this.app.store.site ? this.plan?.extent(this.app.store.site) : null;
    const b = ext ?? planExt ?? L.latLngBounds([0, 0], [10, 10]);
    if (planExt) b.extend(planExt);
    this.grid?.cover(b);
  }

  private drawMap(): void {
    if (!this.map || !this.layer) return;
    const anchors = this.run?.state === 'CALIBRATION_STATE_DONE' ? this.run.anchors ?? [] : [];
    this.layer.show(anchors, Number(this.magnify.value) || 1);
    this.layer.tag();
    this.syncGrid();
    const ext = this.layer.extent(anchors);
    if (ext && this.run && this.fittedRun !== this.run.run_id) {
      this.fittedRun = this.run.run_id;
      this.map.invalidateSize();  // the result table above may have moved or resized the map
      this.map.fitBounds(ext.pad(0.15), { animate: false });
    }
  }
}
