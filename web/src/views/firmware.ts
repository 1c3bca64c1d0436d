// The Firmware page (#/firmware, issue 14): the firmware repository's signed images (upload a file
// as the streamed POST /v1/firmware body, delete), a form that makes a rollout (POST /v1/rollouts),
// and every rollout with its progress per wave, each board's state and failure reason, and the
// pause / resume / abort buttons its state allows. Live: the WebSocket /v1/rollouts:watch names the
// rollout that changed and the page reads that one again (GET /v1/rollouts/{id}); while the socket
// is not open the page polls GET /v1/rollouts every second. Cards and rows are kept by id and
// updated in place (no re-render of the page). The server's refusals are shown as they come.
// Main thread only.
import type { App, View } from '../app';
import { ApiError } from '../api/client';
import {
  boardStateShort,
  boardText,
  fmtBytes,
  rolloutActions,
  rolloutFinished,
  rolloutRequest,
  rolloutStateShort,
  rolloutWatchUrl,
  targetText,
  uploadProblem,
  waveFraction,
  waveText,
  DEFAULT_WAVES,
  type FirmwareImage,
  type Rollout,
  type RolloutBoard,
  type RolloutForm,
} from '../api/firmware';
import { num } from '../api/json';
import { RolloutWatch } from '../stream/rollout-watch';
import { confirmDialog } from '../ui/dialog';
import { clear, fmtTime, h } from '../ui/dom';
import { toast } from '../ui/toast';

const POLL_MS = 1000;
const EVENT_DEBOUNCE_MS = 150;

interface ImageRow {
  tr: HTMLTableRowElement;
  image: FirmwareImage;
}

interface BoardRow {
  tr: HTMLTableRowElement;
  state: HTMLElement;
  from: HTMLElement;
  updated: HTMLElement;
}

/** One rollout on the page; its elements are made once and updated in place. */
class RolloutCard {
  readonly el: HTMLDetailsElement;
  private readonly title = h('span', { class: 'rollout-title' });
  private readonly stateEl = h('span', { testid: 'rollout-state', class: 'badge' });
  private readonly meta = h('p', { class: 'muted rollout-meta' });
  private readonly reason = h('p', { testid: 'rollout-reason', class: 'muted', hidden: true });
  private readonly waves = h('ol', { class: 'rollout-waves' });
  private readonly boardsBody = h('tbody');
  private readonly boardsTable: HTMLTableElement;
  private readonly boardRows = new Map<string, BoardRow>();
  readonly pause = h('button', { type: 'button', testid: 'rollout-pause', class: 'secondary' }, 'Pause');
  readonly resume = h('button', { type: 'button', testid: 'rollout-resume' }, 'Resume');
  readonly abort = h('button', { type: 'button', testid: 'rollout-abort', class: 'danger' }, 'Abort');
  rollout: Rollout;
  /** The boards of the last GetRollout are shown (the list has none). */
  detailed = false;

  constructor(r: Rollout, private readonly label: (id: string) => string) {
    this.rollout = r;
    this.boardsTable = h('table', { testid: 'rollout-boards', class: 'grid-table' },
      h('thead', {}, h('tr', {}, ...['Board', 'Wave', 'State', 'From version', 'Updated'].map((t) => h('th', { scope: 'col' }, t)))),
      this.boardsBody);
    this.el = h('details', { testid: 'rollout', class: 'rollout', 'data-rollout-id': r.id },
      h('summary', {}, this.title, ' ', this.stateEl),
      h('div', { class: 'toolbar' }, this.pause, this.resume, this.abort),
      this.meta, this.reason, this.waves,
      h('div', { class: 'table-wrap' }, this.boardsTable));
    this.update(r);
  }

  update(r: Rollout): void {
    this.rollout = r;
    const st = rolloutStateShort(r.state);
    this.el.dataset.state = st;
    this.title.textContent = `Rollout ${r.id}: image ${r.image_id} (${r.image_version}) to ${targetText(r.target)}`;
    this.stateEl.textContent = st;
    this.stateEl.className = `badge rollout-${st}`;
    this.meta.textContent = `waves ${r.waves || DEFAULT_WAVES} · max failure ratio ${num(r.max_failure_ratio)} · at most ${num(r.max_anchors_down)} anchor(s) down · ` +
      `current wave ${num(r.current_wave)} · by ${r.created_by || '?'} at ${fmtTime(r.created_at_ms)}`;
    this.reason.textContent = r.reason ?? '';
    this.reason.hidden = !r.reason;
    this.reason.className = r.state === 'ROLLOUT_STATE_HALTED' || r.state === 'ROLLOUT_STATE_ABORTED' ? 'problems' : 'muted';
    const can = rolloutActions(r.state);
    this.pause.disabled = !can.pause;
    this.resume.disabled = !can.resume;
    this.abort.disabled = !can.abort;
    this.syncWaves(r);
    if (this.detailed || (r.boards ?? []).length > 0) this.syncBoards(r.boards ?? []);
    this.boardsTable.hidden = !this.detailed;
  }

  private syncWaves(r: Rollout): void {
    const waves = r.wave_progress ?? [];
    while (this.waves.childElementCount > waves.length) this.waves.lastElementChild!.remove();
    waves.forEach((w, i) => {
      let li = this.waves.children[i] as HTMLLIElement | undefined;
      if (!li) {
        li = h('li', { testid: 'rollout-wave' }, h('progress', { max: '1', value: '0' }), ' ', h('span'));
        this.waves.append(li);
      }
      const bar = li.querySelector('progress')!;
      bar.value = waveFraction(w);
      bar.setAttribute('aria-label', `wave ${w.wave} progress`);
      li.querySelector('span')!.textContent = waveText(w);
      Object.assign(li.dataset, {
        wave: String(num(w.wave)), boards: String(num(w.boards)), succeeded: String(num(w.succeeded)),
        failed: String(num(w.failed)), inProgress: String(num(w.in_progress)), queued: String(num(w.queued)),
        skipped: String(num(w.skipped)), started: String(!!w.started), finished: String(!!w.finished),
      });
    });
  }

  private syncBoards(boards: RolloutBoard[]): void {
    this.detailed = true;
    const seen = new Set<string>();
    for (const b of boards) {
      seen.add(b.board_id);
      let row = this.boardRows.get(b.board_id);
      if (!row) {
        const state = h('td'), from = h('td'), updated = h('td');
        const tr = h('tr', { testid: 'rollout-board', 'data-board-id': b.board_id },
          h('th', { scope: 'row', title: b.board_id }, this.label(b.board_id)), h('td', {}, String(num(b.wave))), state, from, updated);
        row = { tr, state, from, updated };
        this.boardRows.set(b.board_id, row);
      }
      const st = boardStateShort(b.state).replace(' ', '_');
      row.tr.dataset.state = st;
      row.tr.dataset.reason = b.reason ?? '';
      row.state.textContent = boardText(b);
      row.state.className = st === 'failed' || st === 'rolled_back' ? 'bad' : st === 'succeeded' ? 'ok' : '';
      row.from.textContent = b.from_version || '—';
      row.updated.textContent = fmtTime(b.updated_at_ms);
      this.boardsBody.append(row.tr);   // keeps the server's order (by wave, then board id)
    }
    for (const [id, row] of this.boardRows)
      if (!seen.has(id)) {
        row.tr.remove();
        this.boardRows.delete(id);
      }
  }
}

export class FirmwareView implements View {
  readonly el: HTMLElement;
  private readonly upload: HTMLInputElement;
  private readonly imagesError = h('div', { testid: 'fw-error', class: 'problems', role: 'alert', hidden: true });
  private readonly imagesBody = h('tbody');
  private readonly imagesEmpty = h('p', { class: 'muted' }, 'No firmware images yet: upload one signed with `uwbctl firmware sign`.');
  private readonly imageRows = new Map<number, ImageRow>();
  // the rollout form
  private readonly roImage = h('select', { id: 'ro-image', testid: 'ro-image' });
  private readonly roKind = h('select', { id: 'ro-target-kind', testid: 'ro-target-kind' },
    h('option', { value: 'role' }, 'by role'), h('option', { value: 'hardware_revision' }, 'by hardware revision'), h('option', { value: 'boards' }, 'these boards'));
  private readonly roRole = h('select', { id: 'ro-role', testid: 'ro-role', 'aria-label': 'Role' },
    h('option', { value: 'tag' }, 'tags'), h('option', { value: 'anchor' }, 'anchors'));
  private readonly roHw = h('input', { id: 'ro-hw', testid: 'ro-hw', class: 'short', placeholder: 'e.g. 1', 'aria-label': 'Hardware revision' });
  private readonly roBoards = h('input', { id: 'ro-boards', testid: 'ro-boards', placeholder: '0xdeca000000000001, 0x…02', 'aria-label': 'Board ids' });
  private readonly roWaves = h('input', { id: 'ro-waves', testid: 'ro-waves', value: DEFAULT_WAVES, 'aria-describedby': 'ro-waves-hint' });
  private readonly roRatio = h('input', { id: 'ro-max-failure', testid: 'ro-max-failure', class: 'short', type: 'text', inputmode: 'decimal', placeholder: '0.1' });
  private readonly roAnchorsDown = h('input', { id: 'ro-max-anchors-down', testid: 'ro-max-anchors-down', class: 'short', type: 'text', inputmode: 'numeric', placeholder: '1' });
  private readonly roPaused = h('input', { type: 'checkbox', id: 'ro-paused', testid: 'ro-paused' });
  private readonly roCreate = h('button', { type: 'button', testid: 'ro-create' }, 'Start rollout');
  private readonly roError = h('div', { testid: 'ro-error', class: 'problems', role: 'alert', hidden: true });
  // the rollouts
  private readonly rolloutsEl = h('div', { testid: 'fw-rollouts', class: 'rollouts' });
  private readonly rolloutsEmpty = h('p', { class: 'muted' }, 'No rollouts yet.');
  private readonly liveEl = h('span', { testid: 'rollouts-live', class: 'conn', 'data-state': 'closed', role: 'status' }, 'offline');
  private readonly cards = new Map<number, RolloutCard>();
  private readonly watch: RolloutWatch;
  private live = false;
  private pollTimer: ReturnType<typeof setTimeout> | null = null;
  private eventTimer: ReturnType<typeof setTimeout> | null = null;
  private readonly dirty = new Set<number>();
  private visible = false;

  constructor(private readonly app: App) {
    this.upload = h('input', { type: 'file', id: 'fw-upload', testid: 'fw-upload', accept: '.uwbi,application/octet-stream' });
    const imagesTable = h('table', { testid: 'fw-images-table', class: 'grid-table' },
      h('caption', {}, 'Signed images in the gateway’s firmware repository.'),
      h('thead', {}, h('tr', {}, ...['Id', 'Version', 'Hardware', 'Signer key', 'Security version', 'Size', 'Uploaded', ''].map((t) => h('th', { scope: 'col' }, t)))),
      this.imagesBody);
    const targetBox = h('span', { class: 'field-inline' }, this.roKind, this.roRole, this.roHw, this.roBoards);
    const form = h('form', { class: 'toolbar ro-form', testid: 'ro-form', 'aria-label': 'New rollout' },
      h('label', { for: 'ro-image' }, 'Image'), this.roImage,
      h('label', { for: 'ro-target-kind' }, 'Target'), targetBox,
      h('label', { for: 'ro-waves' }, 'Waves'), this.roWaves,
      h('span', { id: 'ro-waves-hint', class: 'hint' }, 'cumulative: boards or % of them, e.g. "1, 10%, 100%"'),
      h('label', { for: 'ro-max-failure' }, 'Max failure ratio'), this.roRatio,
      h('label', { for: 'ro-max-anchors-down' }, 'Max anchors down'), this.roAnchorsDown,
      h('label', { class: 'check' }, this.roPaused, ' start paused'),
      this.roCreate);
    this.el = h('section', { class: 'view view-firmware' },
      h('h2', {}, 'Images'),
      h('div', { class: 'toolbar' }, h('label', { for: 'fw-upload', class: 'file-label' }, 'Upload signed image (.uwbi)'), this.upload),
      this.imagesError,
      h('div', { class: 'table-wrap' }, imagesTable), this.imagesEmpty,
      h('h2', {}, 'New rollout'), form, this.roError,
      h('h2', {}, 'Rollouts ', this.liveEl), this.rolloutsEmpty, this.rolloutsEl);

    this.upload.addEventListener('change', () => void this.uploadFile());
    this.roKind.addEventListener('change', () => this.syncForm());
    form.addEventListener('submit', (ev) => {
      ev.preventDefault();
      void this.create();
    });
    this.roCreate.addEventListener('click', () => void this.create());
    this.syncForm();
    this.watch = new RolloutWatch(() => rolloutWatchUrl(location, this.app.store.token ?? ''), {
      onEvent: (e) => this.onEvent(e.rollout_id),
      onState: (open, detail) => this.setLive(open, detail),
    });
  }

  show(): void {
    this.visible = true;
    void this.loadImages();
    void this.loadRollouts();
    this.watch.start();
  }

  hide(): void {
    this.visible = false;
    this.watch.stop();
    this.setLive(false, 'page hidden');
    if (this.pollTimer) clearTimeout(this.pollTimer);
    if (this.eventTimer) clearTimeout(this.eventTimer);
    this.pollTimer = this.eventTimer = null;
  }

  // ---- images ----

  private async loadImages(): Promise<void> {
    try {
      const r = await this.app.api.get<{ images?: FirmwareImage[] }>('/v1/firmware');
      this.syncImages(r.images ?? []);
    } catch (e) {
      this.loadError('loading firmware images', e);
    }
  }

  private syncImages(images: FirmwareImage[]): void {
    const seen = new Set<number>();
    for (const im of images) {
      seen.add(im.id);
      let row = this.imageRows.get(im.id);
      if (!row) {
        const del = h('button', { type: 'button', testid: 'fw-image-delete', class: 'danger', 'aria-label': `Delete image ${im.id}` }, 'Delete');
        del.addEventListener('click', () => void this.deleteImage(im.id));
        const td = (t: string, cls?: string) => h('td', { class: cls }, t);
        const tr = h('tr', { testid: 'fw-image-row', 'data-image-id': im.id, 'data-version': im.version },
          h('th', { scope: 'row' }, String(im.id)), td(im.version), td(String(im.hardware_revision)),
          h('td', { title: im.sha256 ? `payload SHA-256 ${im.sha256}` : '' }, h('code', {}, im.signer_key_id)),
          td(String(im.security_version), 'num'), h('td', { class: 'num', title: `${num(im.size_bytes)} bytes (payload ${num(im.payload_size)})` }, fmtBytes(num(im.size_bytes))),
          h('td', { title: im.uploaded_by }, fmtTime(im.uploaded_at_ms)), h('td', {}, del));
        row = { tr, image: im };
        this.imageRows.set(im.id, row);
      }
      this.imagesBody.append(row.tr);
    }
    for (const [id, row] of this.imageRows)
      if (!seen.has(id)) {
        row.tr.remove();
        this.imageRows.delete(id);
      }
    this.imagesEmpty.hidden = images.length > 0;
    // the form's image choices, newest first; the choice is kept by id
    const before = this.roImage.value;
    clear(this.roImage);
    if (images.length === 0) this.roImage.append(h('option', { value: '' }, '(upload an image first)'));
    for (const im of [...images].reverse())
      this.roImage.append(h('option', { value: String(im.id) }, `${im.id}: ${im.version} (hw ${im.hardware_revision})`));
    if (images.some((im) => String(im.id) === before)) this.roImage.value = before;
  }

  private async uploadFile(): Promise<void> {
    const file = this.upload.files?.[0];
    if (!file) return;
    const problem = uploadProblem(file.name, file.size);
    this.showProblem(this.imagesError, problem ?? '');
    if (problem) {
      this.upload.value = '';
      return;
    }
    try {
      const im = await this.app.api.upload<FirmwareImage>('/v1/firmware', file);
      toast(`Image ${im.id} (${im.version}, hardware ${im.hardware_revision}) uploaded`);
      await this.loadImages();
      this.roImage.value = String(im.id);
    } catch (e) {
      this.showProblem(this.imagesError, e);
    } finally {
      this.upload.value = '';
    }
  }

  private async deleteImage(id: number): Promise<void> {
    this.showProblem(this.imagesError, '');
    const ok = await confirmDialog({ testid: 'fw-delete-confirm', title: `Delete image ${id}?`, body: 'The image file and its record are removed from the gateway.',
      yesId: 'fw-delete-yes', noId: 'fw-delete-no', yesLabel: 'Delete' });
    if (!ok) return;
    try {
      await this.app.api.del(`/v1/firmware/${id}`);
      toast(`Image ${id} deleted`);
    } catch (e) {
      this.showProblem(this.imagesError, e);
    }
    await this.loadImages();
  }

  // ---- the rollout form ----

  private syncForm(): void {
    const k = this.roKind.value;
    this.roRole.hidden = k !== 'role';
    this.roHw.hidden = k !== 'hardware_revision';
    this.roBoards.hidden = k !== 'boards';
  }

  private formValues(): RolloutForm {
    return {
      imageId: this.roImage.value,
      targetKind: this.roKind.value as RolloutForm['targetKind'],
      role: this.roRole.value,
      hardwareRevision: this.roHw.value,
      boards: this.roBoards.value,
      waves: this.roWaves.value,
      maxFailureRatio: this.roRatio.value,
      maxAnchorsDown: this.roAnchorsDown.value,
      startPaused: this.roPaused.checked,
    };
  }

  private async create(): Promise<void> {
    const req = rolloutRequest(this.formValues());
    if (typeof req === 'string') return this.showProblem(this.roError, req);
    this.showProblem(this.roError, '');
    this.roCreate.disabled = true;
    try {
      const r = await this.app.api.post<Rollout>('/v1/rollouts', req);
      toast(`Rollout ${r.id} ${r.state === 'ROLLOUT_STATE_PENDING' ? 'made (paused: resume starts it)' : 'started'}`);
      this.upsert(r, true);
      void this.loadImages(); // the image is in use now
    } catch (e) {
      this.showProblem(this.roError, e);
    } finally {
      this.roCreate.disabled = false;
    }
  }

  // ---- rollouts ----

  private async loadRollouts(): Promise<void> {
    try {
      const r = await this.app.api.get<{ rollouts?: Rollout[] }>('/v1/rollouts');
      const list = r.rollouts ?? [];
      const ids = new Set(list.map((x) => x.id));
      // the boards of every rollout open on the page that was still changing (or not read yet)
      const stale = [...this.cards.values()].filter((c) => c.el.open && (!c.detailed || !rolloutFinished(c.rollout.state))).map((c) => c.rollout.id);
      for (const [id, c] of this.cards)
        if (!ids.has(id)) {
          c.el.remove();
          this.cards.delete(id);
        }
      for (const x of list) this.upsert(x, false);
      await Promise.all(stale.filter((id) => ids.has(id)).map((id) => this.loadRollout(id)));
    } catch (e) {
      this.loadError('loading rollouts', e);
    } finally {
      this.schedulePoll();
    }
  }

  private async loadRollout(id: number): Promise<void> {
    try {
      this.upsert(await this.app.api.get<Rollout>(`/v1/rollouts/${id}`), false);
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) {
        this.cards.get(id)?.el.remove();
        this.cards.delete(id);
      } else this.loadError(`loading rollout ${id}`, e);
    }
  }

  /** A rollout from the list (no boards) or GetRollout; new ones go on top, open when unfinished. */
  private upsert(r: Rollout, fresh: boolean): void {
    let c = this.cards.get(r.id);
    if (!c) {
      c = new RolloutCard(r, (id) => this.app.boardLabel(id));
      const card = c;
      c.el.open = fresh || !rolloutFinished(r.state) || this.cards.size === 0;
      c.el.addEventListener('toggle', () => {
        if (card.el.open && !card.detailed) void this.loadRollout(r.id);
      });
      c.pause.addEventListener('click', () => void this.act(card, 'pause'));
      c.resume.addEventListener('click', () => void this.act(card, 'resume'));
      c.abort.addEventListener('click', () => void this.act(card, 'abort'));
      this.cards.set(r.id, c);
      // newest (largest id) first
      const after = [...this.cards.values()].filter((x) => x.rollout.id < r.id).sort((a, b) => b.rollout.id - a.rollout.id)[0];
      if (after) this.rolloutsEl.insertBefore(c.el, after.el);
      else this.rolloutsEl.append(c.el);
      if (c.el.open && (r.boards ?? []).length === 0) void this.loadRollout(r.id);
    } else {
      // the list has no boards: keep the ones shown until the next GetRollout
      c.update((r.boards ?? []).length === 0 && c.detailed ? { ...r, boards: c.rollout.boards } : r);
    }
    this.rolloutsEmpty.hidden = this.cards.size > 0;
  }

  private async act(card: RolloutCard, verb: 'pause' | 'resume' | 'abort'): Promise<void> {
    const id = card.rollout.id;
    if (verb === 'abort') {
      const ok = await confirmDialog({ testid: 'rollout-abort-confirm', title: `Abort rollout ${id}?`,
        body: 'Boards not yet confirmed get OTA_ABORT: downloads stop, boards on trial roll back to their previous image.',
        yesId: 'rollout-abort-yes', noId: 'rollout-abort-no', yesLabel: 'Abort rollout', noLabel: 'Keep going' });
      if (!ok) return;
    }
    try {
      const r = await this.app.api.post<Rollout>(`/v1/rollouts/${id}:${verb}`, {});
      toast(`Rollout ${id}: ${rolloutStateShort(r.state)}`);
      this.upsert(r, false);
    } catch (e) {
      toast(e instanceof Error ? e.message : String(e), 'error');
      void this.loadRollout(id);
    }
  }

  // ---- live updates ----

  private onEvent(id: number): void {
    this.dirty.add(id);
    if (this.eventTimer) return;
    this.eventTimer = setTimeout(() => {
      this.eventTimer = null;
      const ids = [...this.dirty];
      this.dirty.clear();
      if (ids.some((i) => !this.cards.has(i))) void this.loadRollouts();
      for (const i of ids) if (this.cards.has(i)) void this.loadRollout(i);
    }, EVENT_DEBOUNCE_MS);
  }

  private setLive(open: boolean, detail: string): void {
    const was = this.live;
    this.live = open;
    this.liveEl.dataset.state = open ? 'open' : this.visible ? 'connecting' : 'closed';
    this.liveEl.textContent = open ? 'live' : this.visible ? 'polling' : 'offline';
    this.liveEl.title = open ? 'rollout events over /v1/rollouts:watch' : `no event stream (${detail}): reading every ${POLL_MS / 1000} s`;
    if (open && !was) void this.loadRollouts(); // events before the socket opened are not sent
    else if (!open) this.schedulePoll();
  }

  /** While the event stream is down: GET /v1/rollouts again in POLL_MS. */
  private schedulePoll(): void {
    if (!this.visible || this.live || this.pollTimer) return;
    this.pollTimer = setTimeout(() => {
      this.pollTimer = null;
      if (this.visible && !this.live) void this.loadRollouts();
    }, POLL_MS);
  }

  // ---- messages ----

  private showProblem(el: HTMLElement, e: unknown): void {
    const text = e === '' ? '' : e instanceof Error ? e.message : String(e);
    el.textContent = text;
    el.hidden = text === '';
  }

  private lastError = '';
  private loadError(what: string, e: unknown): void {
    if (e instanceof ApiError && e.status === 401) return this.app.logout(e.message);
    const key = `${what}: ${(e as Error).message}`;
    if (key !== this.lastError) toast(key, 'error');
    this.lastError = key;
  }
}
