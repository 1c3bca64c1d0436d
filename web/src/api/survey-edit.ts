// Survey edits: which fields of an anchor the table's inputs change (the PATCH body) and the history's
// changes_json in words. Pure, no DOM.
import type { Anchor, AnchorPatch } from './types';

export type Field = 'x' | 'y' | 'z' | 'delay';
export const FIELDS: Array<{ f: Field; key: 'x_m' | 'y_m' | 'z_m' | 'antenna_delay_ticks'; label: string; step: string }> = [
  { f: 'x', key: 'x_m', label: 'x (m)', step: '0.001' },
  { f: 'y', key: 'y_m', label: 'y (m)', step: '0.001' },
  { f: 'z', key: 'z_m', label: 'z (m)', step: '0.001' },
  { f: 'delay', key: 'antenna_delay_ticks', label: 'antenna delay (ticks)', step: '1' },
];

/** What the inputs change relative to the anchor; throws naming the first bad input. */
export function anchorPatch(a: Anchor, values: Record<Field, string>): AnchorPatch {
  const patch: AnchorPatch = {};
  for (const { f, key, label } of FIELDS) {
    const text = values[f].trim();
    const v = Number(text);
    if (text === '' || !Number.isFinite(v)) throw new Error(`anchor ${a.id}: ${label} "${values[f]}" is not a number`);
    if (f === 'delay' && (!Number.isInteger(v) || v < 0 || v > 65535)) throw new Error(`anchor ${a.id}: antenna delay must be an integer 0..65535 ticks`);
    if (v !== a[key]) patch[key] = v;
  }
  return patch;
}

/** `{"x_m": {"old": 1, "new": 1.25}}` as "x_m 1 → 1.25"; the raw text when it is not that shape. */
export function describeChanges(json: string): string {
  try {
    const o = JSON.parse(json) as Record<string, unknown>;
    const parts = Object.entries(o).map(([k, v]) => {
      if (v && typeof v === 'object' && ('old' in v || 'new' in v)) {
        const c = v as { old?: unknown; new?: unknown };
        return `${k} ${JSON.stringify(c.old ?? null)} → ${JSON.stringify(c.new ?? null)}`;
      }
      return `${k} ${JSON.stringify(v)}`;
    });
    return parts.join(', ') || 'no field changes';
  } catch {
    return json;
  }
}
