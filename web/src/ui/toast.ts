// Status and error messages of actions: `toast` elements in a live region, removed after a while.
import { h } from './dom';

let region: HTMLElement | null = null;

export function mountToasts(parent: HTMLElement): void {
  region = h('div', { class: 'toasts', 'aria-live': 'polite', role: 'status' });
  parent.append(region);
}

export function toast(message: string, kind: 'info' | 'error' = 'info'): void {
  if (!region) return;
  const el = h('div', { class: `toast toast-${kind}`, testid: 'toast', 'data-kind': kind }, message);
  const close = h('button', { type: 'button', class: 'toast-close', 'aria-label': 'Dismiss' }, '×');
  close.addEventListener('click', () => el.remove());
  el.append(close);
  region.append(el);
  while (region.childElementCount > 4) region.firstElementChild?.remove();
  setTimeout(() => el.remove(), kind === 'error' ? 12000 : 6000);
}

export function toastError(e: unknown): void {
  toast(e instanceof Error ? e.message : String(e), 'error');
}
