// An anchor's status on the map from its board's enrollment and last contact. Pure.
import type { Anchor, Device } from './types';
import { isNoBoard } from './json';

/** A board counts as online when it was seen in the last this many ms. */
export const ONLINE_MS = 10000;

export type AnchorStatus = 'online' | 'stale' | 'no_board' | 'pending';

export function anchorStatus(store: { deviceById(id: string): Device | undefined }, a: Anchor, now = Date.now()): AnchorStatus {
  if (isNoBoard(a.device_id)) return 'no_board';
  const d = store.deviceById(a.device_id);
  if (!d) return 'no_board';
  if (d.state !== 'DEVICE_STATE_APPROVED') return 'pending';
  return now - Number(d.last_seen_ms) < ONLINE_MS ? 'online' : 'stale';
}
