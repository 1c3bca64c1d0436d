// Small DOM helpers: element creation with attributes and children. Main thread only.

type Attr = string | number | boolean | undefined | null;

/** Creates <tag> with attributes (`testid` sets data-testid; false/null/undefined leave one out) and children. */
export function h<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attrs: Record<string, Attr> = {},
  ...children: Array<Node | string | null | undefined | false>
): HTMLElementTagNameMap[K] {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    const name = k === 'testid' ? 'data-testid' : k === 'className' ? 'class' : k;
    el.setAttribute(name, v === true ? '' : String(v));
  }
  for (const c of children) if (c !== null && c !== undefined && c !== false) el.append(c);
  return el;
}

export function clear(el: Element): void {
  while (el.firstChild) el.removeChild(el.firstChild);
}

/** Formats a ms-since-epoch time (int64 string) as local date-time; "never" for 0. */
export function fmtTime(ms: string | number): string {
  const n = Number(ms);
  if (!n) return 'never';
  return new Date(n).toLocaleString();
}

/** "3 s ago" style age of a ms-since-epoch time relative to `now` (ms). */
export function fmtAge(ms: string | number, now = Date.now()): string {
  const n = Number(ms);
  if (!n) return 'never';
  const s = Math.max(0, Math.round((now - n) / 1000));
  if (s < 60) return `${s} s ago`;
  if (s < 3600) return `${Math.round(s / 60)} min ago`;
  return `${Math.round(s / 3600)} h ago`;
}
