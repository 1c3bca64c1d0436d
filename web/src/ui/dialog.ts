// Modal dialogs on the native <dialog> element (focus trapped, Esc cancels). Main thread only.
import { h } from './dom';

export interface ConfirmOptions {
  testid: string;
  title: string;
  body: Node | string;
  yesId: string;
  noId: string;
  yesLabel?: string;
  noLabel?: string;
}

/** Resolves true for yes, false for no or Esc. */
export function confirmDialog(o: ConfirmOptions): Promise<boolean> {
  return new Promise((resolve) => {
    const yes = h('button', { type: 'button', testid: o.yesId }, o.yesLabel ?? 'Yes');
    const no = h('button', { type: 'button', testid: o.noId, class: 'secondary' }, o.noLabel ?? 'No');
    const titleId = `${o.testid}-title`;
    const dlg = h('dialog', { testid: o.testid, 'aria-labelledby': titleId, class: 'dialog' },
      h('h2', { id: titleId }, o.title), h('div', {}, o.body), h('div', { class: 'dialog-buttons' }, no, yes));
    let answered = false;
    const done = (v: boolean) => {
      if (answered) return;
      answered = true;
      dlg.close();
      dlg.remove();
      resolve(v);
    };
    yes.addEventListener('click', () => done(true));
    no.addEventListener('click', () => done(false));
    dlg.addEventListener('cancel', (ev) => {
      ev.preventDefault();
      done(false);
    });
    document.body.append(dlg);
    dlg.showModal();
    yes.focus();
  });
}

export interface FieldSpec {
  name: string;
  label: string;
  value: number;
  step?: string;
  min?: number;
  unit: string;
}

/** A form of number fields; resolves their values by name, or null when cancelled. */
export function numberFormDialog(testid: string, title: string, intro: string, fields: FieldSpec[]): Promise<Record<string, number> | null> {
  return new Promise((resolve) => {
    const inputs = new Map<string, HTMLInputElement>();
    const rows = fields.map((f) => {
      const id = `${testid}-${f.name}`;
      const input = h('input', { id, testid: id, type: 'number', step: f.step ?? 'any', min: f.min, value: String(f.value), required: true });
      inputs.set(f.name, input);
      return h('div', { class: 'field' }, h('label', { for: id }, `${f.label} (${f.unit})`), input);
    });
    const ok = h('button', { type: 'submit', testid: `${testid}-ok` }, 'Apply');
    const cancel = h('button', { type: 'button', testid: `${testid}-cancel`, class: 'secondary' }, 'Cancel');
    const err = h('p', { class: 'error', role: 'alert', hidden: true });
    const form = h('form', { method: 'dialog' }, h('h2', { id: `${testid}-title` }, title), h('p', {}, intro), ...rows, err,
      h('div', { class: 'dialog-buttons' }, cancel, ok));
    const dlg = h('dialog', { testid, 'aria-labelledby': `${testid}-title`, class: 'dialog' }, form);
    let answered = false;
    const done = (v: Record<string, number> | null) => {
      if (answered) return;
      answered = true;
      dlg.close();
      dlg.remove();
      resolve(v);
    };
    form.addEventListener('submit', (ev) => {
      ev.preventDefault();
      const out: Record<string, number> = {};
      for (const f of fields) {
        const v = Number(inputs.get(f.name)!.value);
        if (!Number.isFinite(v) || inputs.get(f.name)!.value.trim() === '') {
          err.textContent = `${f.label}: enter a number (${f.unit})`;
          err.hidden = false;
          inputs.get(f.name)!.focus();
          return;
        }
        out[f.name] = v;
      }
      done(out);
    });
    cancel.addEventListener('click', () => done(null));
    dlg.addEventListener('cancel', (ev) => {
      ev.preventDefault();
      done(null);
    });
    document.body.append(dlg);
    dlg.showModal();
    inputs.get(fields[0].name)?.focus();
  });
}
