// Helpers for the REST JSON mapping: 64-bit integers arrive as decimal strings, board ids as "0x" +
// 16 hex digits, wrapper types as a plain value or null, enums as names. Pure functions, no DOM.
import type { CrossCheck, Estimate, PositionUpdate } from './types';

/** A JSON int64/uint64 (string or number) as a JS number; `fallback` when absent or not a number.
 *  Exact up to 2^53; use for versions, revisions, counts and times, never for device ids. */
export function num(v: unknown, fallback = 0): number {
  if (typeof v === 'number') return Number.isFinite(v) ? v : fallback;
  if (typeof v === 'string' && v.trim() !== '') {
    const n = Number(v);
    return Number.isFinite(n) ? n : fallback;
  }
  return fallback;
}

/** A wrapper-typed member (google.protobuf.DoubleValue etc.): the value, or undefined when null/absent. */
export function wrapped(v: unknown): number | undefined {
  if (v === null || v === undefined) return undefined;
  if (typeof v === 'object' && v !== null && 'value' in v) return wrapped((v as { value: unknown }).value);
  const n = num(v, NaN);
  return Number.isNaN(n) ? undefined : n;
}

/** A board id in its one form, "0x" + 16 lower-case hex digits (as the API, the logs and uwbctl show it),
 *  from that form, shorter or upper-case hex, or decimal; the input unchanged if it is not a 64-bit id. */
export function deviceHex(id: string): string {
  if (!/^(0[xX][0-9a-fA-F]{1,16}|\d{1,20})$/.test(id)) return id;
  const v = BigInt(id);
  if (v >= 1n << 64n) return id;
  return '0x' + v.toString(16).padStart(16, '0');
}

/** True for "no board" (an id of 0 in any form, or none at all). */
export function isNoBoard(id: string | null | undefined): boolean {
  return !id || deviceHex(id) === '0x0000000000000000';
}

/** A board id short enough for a map label: the hex form, or its last 4 hex digits after '…' when longer than 6. */
export function deviceShort(id: string): string {
  const hex = deviceHex(id);
  return hex.startsWith('0x') && hex.length > 8 ? '…' + hex.slice(-4) : hex;
}

/** Nanoseconds since the epoch (int64 string) to seconds since the epoch (double, ~0.2 µs resolution). */
export function nsToSeconds(ns: unknown): number {
  if (typeof ns === 'string' && /^-?\d+$/.test(ns)) {
    // Split to keep the sub-second part exact before the division.
    const big = BigInt(ns);
    const whole = big / 1000000000n;
    const frac = big - whole * 1000000000n;
    return Number(whole) + Number(frac) / 1e9;
  }
  return num(ns) / 1e9;
}

export type CrossCheckShort = 'agree' | 'diverged' | 'no_data';

/** CROSS_CHECK_* name (or its number) to the short form used by the page's data-crosscheck. */
export function crossCheckShort(v: CrossCheck | number | string | undefined | null): CrossCheckShort {
  if (v === 'CROSS_CHECK_AGREE' || v === 1) return 'agree';
  if (v === 'CROSS_CHECK_DIVERGED' || v === 2) return 'diverged';
  return 'no_data';
}

/** The xy block of a 3x3 covariance given as its upper triangle (xx xy xz yy yz zz, m^2). */
export function covXY(cov: readonly number[] | undefined | null): { xx: number; xy: number; yy: number } | null {
  if (!cov || cov.length < 4) return null;
  const xx = cov[0], xy = cov[1], yy = cov[3];
  if (![xx, xy, yy].every((v) => typeof v === 'number' && Number.isFinite(v))) return null;
  return { xx, xy, yy };
}

/** An estimate's xy position when the estimate is valid. */
export function estimateXY(e: Estimate | null | undefined): { x: number; y: number } | null {
  if (!e || !e.valid || !e.position) return null;
  const x = e.position.x_m ?? 0, y = e.position.y_m ?? 0;
  return Number.isFinite(x) && Number.isFinite(y) ? { x, y } : null;
}

/** Parses one WebSocket text frame into a PositionUpdate; throws an Error naming the problem. */
export function parsePositionUpdate(text: string): PositionUpdate {
  let v: unknown;
  try {
    v = JSON.parse(text);
  } catch (e) {
    throw new Error(`position update: bad JSON (${(e as Error).message})`);
  }
  if (typeof v !== 'object' || v === null || Array.isArray(v)) throw new Error('position update: not an object');
  const o = v as Record<string, unknown>;
  if (typeof o.tag_id !== 'string' && typeof o.tag_id !== 'number') throw new Error('position update: tag_id missing');
  return {
    tag_id: deviceHex(String(o.tag_id)),
    t_ns: String(o.t_ns ?? '0'),
    server: (o.server as Estimate | null) ?? null,
    tag: (o.tag as Estimate | null) ?? null,
    discrepancy_m: num(o.discrepancy_m),
    discrepancy_normalised: num(o.discrepancy_normalised),
    cross_check: (o.cross_check as CrossCheck) ?? 'CROSS_CHECK_NO_DATA',
    diverged_since_ns: String(o.diverged_since_ns ?? '0'),
    measurements: Array.isArray(o.measurements)
      ? (o.measurements as PositionUpdate['measurements']).map((m) => ({ ...m, anchor_device_id: deviceHex(String(m.anchor_device_id)) }))
      : [],
    dropped_before: String(o.dropped_before ?? '0'),
    asked_rate_hz: num(o.asked_rate_hz),
    achieved_rate_hz: num(o.achieved_rate_hz),
  };
}
