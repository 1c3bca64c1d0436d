// The survey editor (#/survey): anchors in a table with inline editing (Enter or Save sends a PATCH
// with expected_version), delete, add, CSV import / export, per-anchor change history, and after an
// edit the boards' acks of the new config revision (AckPanel). Rows are kept by anchor id so that
// a reload does not throw away what is being typed.
import type { App, View } from '../app';
import type { Anchor, AnchorHistoryEntry, AnchorPatch, AnchorResponse, ExportAnchorsResponse, ImportAnchorsResponse } from '../api/types';
import { seg } from '../api/client';
import { deviceHex, deviceShort, isNoBoard, num } from '../api/json';
import { parseSurveyCsv } from '../math/csv';
import { anchorPatch, describeChanges, FIELDS, type Field } from '../api/survey-edit';
import { confirmDialog } from '../ui/dialog';
import { clear, fmtTime, h } from '../ui/dom';
import { toast, toastError } from '../ui/toast';

interface Row {
  tr: HTMLTableRowElement;
  inputs: Map<Field, HTMLInputElement>;
  version: HTMLElement;
  board: HTMLElement;
  updated: HTMLElement;
  anchor: Anchor;
}

export class SurveyView implements View {
  readonly el: HTMLElement;
  private readonly tbody: HTMLTableSectionElement;
  private readonly rows = new Map<string, Row>();
  private readonly historyBox: HTMLElement;
  private readonly problems: HTMLElement;

  constructor(private readonly app: App) {
    this.tbody = h('tbody');
    const table = h('table', { testid: 'survey-table', class: 'grid-table' },
      h('caption', {}, 'Anchors (site frame, metres). Edit a cell, then Enter or Save.'),
      h('thead', {}, h('tr', {}, ...['Anchor', 'Board', 'x (m)', 'y (m)', 'z (m)', 'Delay (ticks)', 'Version', 'Updated', 'Actions'].map((t) => h('th', { scope: 'col', class: t === 'Updated' ? 'wide-only' : undefined }, t)))),
      this.tbody);
    const importInput = h('input', { type: 'file', id: 'survey-import', testid: 'survey-import', accept: '.csv,text/csv' });
    const exportBtn = h('button', { type: 'button', testid: 'survey-export', class: 'secondary' }, 'Export CSV');
    importInput.addEventListener('change', () => {
      const f = importInput.files?.[0];
      if (f) void this.importCsv(f).finally(() => (importInput.value = ''));
    });
    exportBtn.addEventListener('click', () => void this.exportCsv());
    this.problems = h('ul', { class: 'problems', hidden: true, role: 'alert' });
    this.historyBox = h('section', { class: 'history', hidden: true, 'aria-label': 'Anchor history' });
    this.el = h('section', { class: 'view view-survey' },
      h('div', { class: 'toolbar' },
        h('label', { for: 'survey-import', class: 'file-label' }, 'Import CSV (id,x,y,z[,antenna_delay][,device])'), importInput,
        exportBtn),
      this.problems,
      h('div', { class: 'table-wrap' }, table),
      this.addForm(),
      this.historyBox);
    app.store.anchorsChanged.on(() => this.sync());
    app.store.devicesChanged.on(() => this.syncBoards());
  }

  private addForm(): HTMLElement {
    const mk = (name: string, label: string, type = 'number', step = '0.001') => {
      const id = `anchor-new-${name}`;
      const input = h('input', { id, testid: id, type, step: type === 'number' ? step : undefined, required: name === 'id', class: type === 'number' ? 'short' : undefined });
      return { input, el: h('span', { class: 'field-inline' }, h('label', { for: id }, label), input) };
    };
    const id = mk('id', 'Id', 'text'), x = mk('x', 'x (m)'), y = mk('y', 'y (m)'), z = mk('z', 'z (m)'), d = mk('delay', 'Delay (ticks)', 'number', '1');
    const submit = h('button', { type: 'submit', testid: 'anchor-add' }, 'Add anchor');
    const form = h('form', { class: 'add-anchor', 'aria-label': 'Add an anchor' }, id.el, x.el, y.el, z.el, d.el, submit);
    form.addEventListener('submit', (ev) => {
      ev.preventDefault();
      const val = (i: HTMLInputElement, what: string) => {
        const v = i.value.trim() === '' ? 0 : Number(i.value);
        if (!Number.isFinite(v)) throw new Error(`new anchor: ${what} "${i.value}" is not a number`);
        return v;
      };
      let body: Record<string, unknown>;
      try {
        body = { id: id.input.value.trim(), x_m: val(x.input, 'x'), y_m: val(y.input, 'y'), z_m: val(z.input, 'z'), antenna_delay_ticks: val(d.input, 'antenna delay') };
      } catch (e) {
        toastError(e);
        return;
      }
      if (this.app.store.site) body.site_id = this.app.store.site.id;
      this.app.api.post<AnchorResponse>('/v1/anchors', body)
        .then((r) => {
          toast(`Anchor ${r.anchor.id} added`);
          form.reset();
          this.app.ack.watch(num(r.config_revision), `Anchor ${r.anchor.id} added`);
          return this.app.reloadAnchors();
        })
        .catch(toastError);
    });
    return form;
  }

  private sync(): void {
    const seen = new Set<string>();
    for (const a of this.app.store.anchors) {
      seen.add(a.id);
      const row = this.rows.get(a.id) ?? this.makeRow(a);
      const before = row.anchor;
      row.anchor = a;
      for (const { f, key } of FIELDS) {
        const input = row.inputs.get(f)!;
        // keep what the operator is typing; replace values nobody touched
        if (input.value === String(before[key]) || input.dataset.dirty !== 'true') {
          input.value = String(a[key]);
          input.dataset.dirty = 'false';
          input.classList.remove('dirty');
        }
      }
      row.version.textContent = String(a.version);
      row.updated.textContent = fmtTime(a.updated_at_ms);
      this.tbody.append(row.tr); // keeps the store's order
    }
    for (const [id, r] of this.rows)
      if (!seen.has(id)) {
        r.tr.remove();
        this.rows.delete(id);
      }
    this.syncBoards();
  }

  private syncBoards(): void {
    for (const r of this.rows.values()) {
      const d = r.anchor.device_id;
      const none = isNoBoard(d);
      const dev = !none ? this.app.store.deviceById(d) : undefined;
      r.board.textContent = none ? '—' : deviceShort(d);
      r.board.title = (none ? '' : `${deviceHex(d)}: `) + (dev ? `${dev.state.replace('DEVICE_STATE_', '').toLowerCase()}, acked revision ${dev.acked_revision}` : none ? 'no board' : 'board not enrolled');
    }
  }

  private makeRow(a: Anchor): Row {
    const inputs = new Map<Field, HTMLInputElement>();
    const cells = FIELDS.map(({ f, label, step }) => {
      const input = h('input', { type: 'number', step, testid: `anchor-${f}`, 'aria-label': `Anchor ${a.id} ${label}`, class: 'cell-input' });
      input.addEventListener('input', () => {
        input.dataset.dirty = 'true';
        input.classList.add('dirty');
      });
      input.addEventListener('keydown', (ev) => {
        if (ev.key === 'Enter') {
          ev.preventDefault();
          void this.save(a.id);
        } else if (ev.key === 'Escape') {
          const row = this.rows.get(a.id);
          if (row) this.resetInputs(row);
        }
      });
      inputs.set(f, input);
      return h('td', {}, input);
    });
    const save = h('button', { type: 'button', testid: 'anchor-save', 'aria-label': `Save anchor ${a.id}` }, 'Save');
    const hist = h('button', { type: 'button', testid: 'anchor-history', class: 'secondary', 'aria-label': `History of anchor ${a.id}` }, 'History');
    const del = h('button', { type: 'button', testid: 'anchor-delete', class: 'danger', 'aria-label': `Delete anchor ${a.id}` }, 'Delete');
    save.addEventListener('click', () => void this.save(a.id));
    hist.addEventListener('click', () => void this.showHistory(a.id));
    del.addEventListener('click', () => void this.remove(a.id));
    const version = h('td', { class: 'num' });
    const board = h('td');
    const updated = h('td', { class: 'muted wide-only' });
    const tr = h('tr', { testid: 'anchor-row', 'data-anchor-id': a.id },
      h('th', { scope: 'row' }, a.id), board, ...cells, version, updated, h('td', {}, h('div', { class: 'actions' }, save, hist, del)));
    const row: Row = { tr, inputs, version, board, updated, anchor: a };
    this.rows.set(a.id, row);
    return row;
  }

  private resetInputs(row: Row): void {
    for (const { f, key } of FIELDS) {
      const i = row.inputs.get(f)!;
      i.value = String(row.anchor[key]);
      i.dataset.dirty = 'false';
      i.classList.remove('dirty');
    }
  }

  private async save(id: string): Promise<void> {
    const row = this.rows.get(id);
    if (!row) return;
    let patch: AnchorPatch;
    try {
      const v = Object.fromEntries(FIELDS.map(({ f }) => [f, row.inputs.get(f)!.value])) as Record<Field, string>;
      patch = anchorPatch(row.anchor, v);
    } catch (e) {
      toastError(e);
      return;
    }
    if (Object.keys(patch).length === 0) {
      toast(`Anchor ${id}: nothing changed`);
      return;
    }
    patch.expected_version = row.anchor.version;
    try {
      const r = await this.app.api.patch<AnchorResponse>(`/v1/anchors/${seg(id)}`, patch);
      row.anchor = r.anchor;
      this.resetInputs(row);
      row.version.textContent = String(r.anchor.version);
      toast(`Anchor ${id} saved (version ${r.anchor.version})`);
      this.app.ack.watch(num(r.config_revision), `Anchor ${id} saved`);
    } catch (e) {
      toastError(e);
    }
    await this.app.reloadAnchors();
  }

  private async remove(id: string): Promise<void> {
    const row = this.rows.get(id);
    if (!row) return;
    const a = row.anchor;
    const ok = await confirmDialog({
      testid: 'delete-confirm',
      title: `Delete anchor ${id}?`,
      body: `At (${a.x_m}, ${a.y_m}, ${a.z_m}) m, version ${a.version}. The boards get a new config without it; its history stays.`,
      yesId: 'delete-confirm-yes',
      noId: 'delete-confirm-no',
      yesLabel: 'Delete',
      noLabel: 'Keep',
    });
    if (!ok) return;
    try {
      await this.app.api.del(`/v1/anchors/${seg(id)}?expected_version=${row.anchor.version}`);
      toast(`Anchor ${id} deleted (its history keeps the last position)`);
      this.app.ack.watch(0, `Anchor ${id} deleted`);
    } catch (e) {
      toastError(e);
    }
    await this.app.reloadAnchors();
  }

  private async showHistory(id: string): Promise<void> {
    let r: { entries?: AnchorHistoryEntry[] };
    try {
      r = await this.app.api.get(`/v1/anchors/${seg(id)}/history`);
    } catch (e) {
      toastError(e);
      return;
    }
    clear(this.historyBox);
    this.historyBox.hidden = false;
    const close = h('button', { type: 'button', class: 'secondary' }, 'Close');
    close.addEventListener('click', () => (this.historyBox.hidden = true));
    const list = h('ol', { testid: 'history-list', 'data-anchor-id': id, class: 'history-list' });
    for (const e of r.entries ?? []) list.append(h('li', { testid: 'history-entry' },
      h('strong', {}, e.action), ` ${fmtTime(e.at_ms)} by ${e.who || 'unknown'}: `, describeChanges(e.changes_json)));
    if (!(r.entries ?? []).length) list.append(h('li', { class: 'muted' }, 'no history'));
    this.historyBox.append(h('h2', {}, `History of anchor ${id}`), list, close);
    close.focus();
  }

  private async importCsv(file: File): Promise<void> {
    const text = await file.text();
    const parsed = parseSurveyCsv(text);
    clear(this.problems);
    this.problems.hidden = parsed.problems.length === 0;
    if (parsed.problems.length) {
      for (const p of parsed.problems) this.problems.append(h('li', {}, `${file.name} line ${p.line}: ${p.message}`));
      toast(`${file.name}: ${parsed.problems.length} bad line(s), nothing imported`, 'error');
      return;
    }
    try {
      const r = await this.app.api.post<ImportAnchorsResponse>('/v1/anchors:import', { csv: text });
      const added = r.added ?? [], kept = r.kept_existing ?? [];
      toast(`Imported ${file.name}: ${added.length} added${added.length ? ` (${added.join(', ')})` : ''}, ${kept.length} already there and kept as edited. ` +
        'The gateway picks new anchors up at its next survey reload.');
    } catch (e) {
      toastError(e);
    }
    await this.app.reloadAnchors();
  }

  private async exportCsv(): Promise<void> {
    try {
      const r = await this.app.api.get<ExportAnchorsResponse>('/v1/anchors:export');
      const url = URL.createObjectURL(new Blob([r.csv], { type: 'text/csv' }));
      const a = h('a', { href: url, download: 'survey.csv', hidden: true });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10000);
      toast(`Exported ${(r.rows ?? []).length} anchors to survey.csv`);
    } catch (e) {
      toastError(e);
    }
  }

  show(): void {
    this.sync();
  }
  hide(): void {}
}
