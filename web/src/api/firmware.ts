// Firmware images, rollouts and a board's OTA state (issue 14; proto/uwb/v1/firmware.proto,
// rollouts.proto, devices.proto DeviceOta; docs/api.md "Firmware", "Rollouts"): the JSON shapes,
// the create request of the page's form (bad fields named, the same checks as the server's),
// which actions a rollout's state allows, wave progress and state texts. Pure functions, no DOM.
import type { Int64 } from './types';
import { deviceHex, num } from './json';

/** firmware.proto FirmwareImage. uint32 members are JSON numbers, int64 decimal strings. */
export interface FirmwareImage {
  id: number;
  version: string;
  hardware_revision: number;
  security_version: number;
  payload_size: number;      // bytes after the 160-byte header
  sha256: string;            // of the payload, hex
  signer_key_id: string;     // 16 hex digits
  uploaded_at_ms: Int64;
  uploaded_by: string;
  size_bytes: number;        // the whole file
}

export type RolloutState =
  | 'ROLLOUT_STATE_UNSPECIFIED'
  | 'ROLLOUT_STATE_PENDING'
  | 'ROLLOUT_STATE_RUNNING'
  | 'ROLLOUT_STATE_PAUSED'
  | 'ROLLOUT_STATE_HALTED'
  | 'ROLLOUT_STATE_ABORTED'
  | 'ROLLOUT_STATE_COMPLETED';

export type BoardRolloutState =
  | 'BOARD_ROLLOUT_STATE_UNSPECIFIED'
  | 'BOARD_ROLLOUT_STATE_QUEUED'
  | 'BOARD_ROLLOUT_STATE_OFFERED'
  | 'BOARD_ROLLOUT_STATE_DOWNLOADING'
  | 'BOARD_ROLLOUT_STATE_READY'
  | 'BOARD_ROLLOUT_STATE_APPLYING'
  | 'BOARD_ROLLOUT_STATE_TRIAL'
  | 'BOARD_ROLLOUT_STATE_SUCCEEDED'
  | 'BOARD_ROLLOUT_STATE_FAILED'
  | 'BOARD_ROLLOUT_STATE_ROLLED_BACK'
  | 'BOARD_ROLLOUT_STATE_SKIPPED';

/** rollouts.proto RolloutTarget: exactly one member (a oneof). */
export interface RolloutTarget {
  role?: string;                       // "tag" | "anchor"
  hardware_revision?: string;
  boards?: { board_ids: string[] };    // "0x" + 16 hex digits
}

export interface RolloutBoard {
  board_id: string;
  wave: number;          // 1-based
  anchor: boolean;
  site_id: Int64;
  state: BoardRolloutState;
  reason: string;
  from_version: string;
  bytes_received: number;
  updated_at_ms: Int64;
}

export interface WaveProgress {
  wave: number;
  boards: number;
  queued: number;
  in_progress: number;   // offered .. trial
  succeeded: number;
  failed: number;        // failed + rolled back
  skipped: number;
  started: boolean;
  finished: boolean;
}

export interface Rollout {
  id: number;
  image_id: number;
  image_version: string;
  target: RolloutTarget | null;
  waves: string;
  max_failure_ratio: number;
  max_anchors_down: number;
  download_timeout_s: number;
  apply_timeout_s: number;
  apply_delay_ms: number;
  state: RolloutState;
  current_wave: number;
  reason: string;
  created_by: string;
  created_at_ms: Int64;
  updated_at_ms: Int64;
  wave_progress: WaveProgress[];
  boards: RolloutBoard[];   // GetRollout only
}

/** One JSON frame of WebSocket /v1/rollouts:watch (seq 0 on the live stream). */
export interface RolloutEvent {
  seq: Int64;
  rollout_id: number;
  board_id: string;
  at_ms: Int64;
  state: string;
  detail: string;
}

export interface CreateRolloutRequest {
  image_id: number;
  target: RolloutTarget;
  waves: string;
  max_failure_ratio?: number;
  max_anchors_down?: number;
  download_timeout_s?: number;
  apply_timeout_s?: number;
  start_paused?: boolean;
}

// ---- images ----

/** Bytes for people: "812 B", "4.0 KiB", "1.50 MiB". */
export function fmtBytes(n: number): string {
  if (!Number.isFinite(n) || n < 1024) return `${Math.max(0, Math.round(n || 0))} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} KiB`;
  return `${(n / (1024 * 1024)).toFixed(2)} MiB`;
}

/** The largest upload the server takes (docs/api.md "Firmware": 160-byte header + 16 MiB). */
export const MAX_IMAGE_BYTES = 160 + 16 * 1024 * 1024;

/** Why a file cannot be an image before it is sent (null: send it; the server checks the rest). */
export function uploadProblem(name: string, size: number): string | null {
  if (size <= 160) return `${name}: ${size} bytes is not a firmware image (the header alone is 160 bytes)`;
  if (size > MAX_IMAGE_BYTES) return `${name}: ${size} bytes, above the gateway's limit of ${MAX_IMAGE_BYTES} bytes (160 + 16 MiB)`;
  return null;
}

// ---- the create form ----

export const DEFAULT_WAVES = '1,10%,100%';

/** The waves text as the server parses it (daemon/store/rollout_records.cpp ParseWaves): null when
 *  good, else the message naming the item. Empty = the server's default. */
export function wavesProblem(text: string): string | null {
  if (text.trim() === '') return null;
  const items = text.split(',');
  let lastPercent = 0;
  for (let i = 0; i < items.length; i++) {
    const item = items[i].trim();
    const where = `waves[${i}] "${item}"`;
    if (item === '') return `${where}: empty`;
    if (item.endsWith('%')) {
      const n = item.slice(0, -1);
      const p = Number(n);
      if (n === '' || !/^[0-9]*\.?[0-9]+$/.test(n) || !(p > 0 && p <= 100)) return `${where}: a percentage must be in (0, 100]`;
      if (p <= lastPercent) return `${where}: percentages are cumulative and must grow`;
      lastPercent = p;
    } else {
      if (!/^\d+$/.test(item) || Number(item) < 1 || Number(item) > 1000000) return `${where}: a board count must be 1..1000000 (or a percentage N%)`;
    }
  }
  return null;
}

/** Board ids separated by commas, spaces or new lines, each hex ("0x…", 1..16 digits) or decimal;
 *  the ids in their "0x" + 16 digit form, or the message naming the first bad one. */
export function parseBoardList(text: string): string[] | string {
  const items = text.split(/[\s,;]+/).filter((s) => s !== '');
  if (items.length === 0) return 'boards: name at least one board id';
  const out: string[] = [];
  for (const [i, s] of items.entries()) {
    const hex = deviceHex(s);
    if (!/^0x[0-9a-f]{16}$/.test(hex)) return `boards[${i}] "${s}": not a board id (0x and 1..16 hex digits, or decimal)`;
    if (!out.includes(hex)) out.push(hex);
  }
  return out;
}

export interface RolloutForm {
  imageId: string;                              // the select's value; "" = none chosen
  targetKind: 'role' | 'hardware_revision' | 'boards';
  role: string;                                 // "tag" | "anchor"
  hardwareRevision: string;
  boards: string;
  waves: string;
  maxFailureRatio: string;                      // "" = the server's 0.1
  maxAnchorsDown: string;                       // "" = 1
  startPaused: boolean;
}

/** The CreateRolloutRequest of the form, or a message naming the first bad field. */
export function rolloutRequest(f: RolloutForm): CreateRolloutRequest | string {
  const image = Number(f.imageId);
  if (f.imageId === '' || !Number.isInteger(image) || image < 1) return 'Image: choose an uploaded image';
  let target: RolloutTarget;
  if (f.targetKind === 'role') {
    if (f.role !== 'tag' && f.role !== 'anchor') return 'Target role: "tag" or "anchor"';
    target = { role: f.role };
  } else if (f.targetKind === 'hardware_revision') {
    const hw = f.hardwareRevision.trim();
    if (!/^\d+$/.test(hw) || Number(hw) > 65535) return `Target hardware revision "${hw}": a number 0..65535`;
    target = { hardware_revision: String(Number(hw)) };
  } else {
    const ids = parseBoardList(f.boards);
    if (typeof ids === 'string') return `Target ${ids}`;
    target = { boards: { board_ids: ids } };
  }
  const waves = f.waves.trim();
  const wp = wavesProblem(waves);
  if (wp) return `Waves: ${wp}`;
  const req: CreateRolloutRequest = { image_id: image, target, waves };
  if (f.maxFailureRatio.trim() !== '') {
    const r = Number(f.maxFailureRatio);
    if (!Number.isFinite(r) || r < 0 || r > 1) return `Max failure ratio "${f.maxFailureRatio.trim()}": a number from 0 to 1 (0.1 = 10 % of a wave)`;
    req.max_failure_ratio = r;
  }
  if (f.maxAnchorsDown.trim() !== '') {
    const k = Number(f.maxAnchorsDown);
    if (!Number.isInteger(k) || k < 1 || k > 1000) return `Max anchors down "${f.maxAnchorsDown.trim()}": a whole number 1..1000`;
    req.max_anchors_down = k;
  }
  if (f.startPaused) req.start_paused = true;
  return req;
}

// ---- rollouts ----

export const rolloutStateShort = (s: string | undefined): string => (s ?? '').replace('ROLLOUT_STATE_', '').toLowerCase() || 'unspecified';
export const boardStateShort = (s: string | undefined): string =>
  (s ?? '').replace('BOARD_ROLLOUT_STATE_', '').toLowerCase().replace('_', ' ') || 'unspecified';

/** halted, aborted and completed rollouts change no more. */
export function rolloutFinished(s: RolloutState | string): boolean {
  return s === 'ROLLOUT_STATE_HALTED' || s === 'ROLLOUT_STATE_ABORTED' || s === 'ROLLOUT_STATE_COMPLETED';
}

/** Which buttons a rollout in state `s` allows (the server's rules, docs/api.md "Rollouts"):
 *  pause while running or pending, resume while paused or pending, abort until aborted or completed. */
export function rolloutActions(s: RolloutState | string): { pause: boolean; resume: boolean; abort: boolean } {
  return {
    pause: s === 'ROLLOUT_STATE_RUNNING' || s === 'ROLLOUT_STATE_PENDING',
    resume: s === 'ROLLOUT_STATE_PAUSED' || s === 'ROLLOUT_STATE_PENDING',
    abort: s !== 'ROLLOUT_STATE_ABORTED' && s !== 'ROLLOUT_STATE_COMPLETED' && s !== 'ROLLOUT_STATE_UNSPECIFIED',
  };
}

/** A wave's finished share: (succeeded + failed + skipped) / boards; 1 for an empty wave. */
export function waveFraction(w: WaveProgress): number {
  const n = num(w.boards);
  if (n <= 0) return 1;
  return Math.min(1, (num(w.succeeded) + num(w.failed) + num(w.skipped)) / n);
}

/** "wave 2 (running): 3 of 10 succeeded, 1 failed, 2 in progress, 4 queued" — zero counts left out. */
export function waveText(w: WaveProgress): string {
  const st = w.finished ? 'done' : w.started ? 'running' : 'waiting';
  const parts = [`${num(w.succeeded)} of ${num(w.boards)} succeeded`];
  if (num(w.failed)) parts.push(`${num(w.failed)} failed`);
  if (num(w.skipped)) parts.push(`${num(w.skipped)} skipped`);
  if (num(w.in_progress)) parts.push(`${num(w.in_progress)} in progress`);
  if (num(w.queued)) parts.push(`${num(w.queued)} queued`);
  return `wave ${num(w.wave)} (${st}): ${parts.join(', ')}`;
}

/** The target in words: "role tag", "hardware revision 1", "3 boards". */
export function targetText(t: RolloutTarget | null | undefined): string {
  if (!t) return '—';
  if (t.role) return `role ${t.role}`;
  if (t.hardware_revision) return `hardware revision ${t.hardware_revision}`;
  if (t.boards) return `${t.boards.board_ids.length} board${t.boards.board_ids.length === 1 ? '' : 's'}`;
  return '—';
}

/** One board of a rollout: "downloading 12.0 KiB", "failed: signature: untrusted signer". */
export function boardText(b: RolloutBoard): string {
  const st = boardStateShort(b.state);
  if (b.state === 'BOARD_ROLLOUT_STATE_DOWNLOADING' && num(b.bytes_received) > 0) return `${st} ${fmtBytes(num(b.bytes_received))}`;
  if (b.reason && (b.state === 'BOARD_ROLLOUT_STATE_FAILED' || b.state === 'BOARD_ROLLOUT_STATE_ROLLED_BACK')) return `${st}: ${b.reason}`;
  return st;
}

/** The rollout id an event of the watch stream is about, or null for a frame that is not one. */
export function parseRolloutEvent(text: string): RolloutEvent | null {
  try {
    const v = JSON.parse(text) as Partial<RolloutEvent>;
    if (typeof v !== 'object' || v === null || !(num(v.rollout_id) > 0)) return null;
    return {
      seq: String(v.seq ?? '0'),
      rollout_id: num(v.rollout_id),
      board_id: String(v.board_id ?? '0x0000000000000000'),
      at_ms: String(v.at_ms ?? '0'),
      state: String(v.state ?? ''),
      detail: String(v.detail ?? ''),
    };
  } catch {
    return null;
  }
}

export function rolloutWatchUrl(loc: { protocol: string; host: string }, token: string, id = 0): string {
  const proto = loc.protocol === 'https:' ? 'wss:' : 'ws:';
  return `${proto}//${loc.host}/v1/rollouts:watch?id=${id}&access_token=${encodeURIComponent(token)}`;
}

// ---- a board's OTA state (Devices page) ----

export type DeviceOtaState =
  | 'DEVICE_OTA_STATE_UNSPECIFIED'
  | 'DEVICE_OTA_STATE_IDLE'
  | 'DEVICE_OTA_STATE_DOWNLOADING'
  | 'DEVICE_OTA_STATE_VERIFYING'
  | 'DEVICE_OTA_STATE_READY'
  | 'DEVICE_OTA_STATE_APPLIED'
  | 'DEVICE_OTA_STATE_FAILED'
  | 'DEVICE_OTA_STATE_TRIAL'
  | 'DEVICE_OTA_STATE_ROLLED_BACK';

/** devices.proto DeviceOta: the board's latest OtaStatus since uwbd started (absent: none). */
export interface DeviceOta {
  state: DeviceOtaState;
  image_id: number;
  image_version: string;
  bytes_received: number;
  image_size_bytes: number;   // 0 = unknown
  error: string;              // OtaError name without OTA_ERROR_, "" = none
  error_detail: string;
  running_version: string;
  updated_ms: Int64;
}

/** The OTA cell of the Devices page: text, its tooltip and a short state for data-ota.
 *  "downloading 37 %" (of a known size), "failed: HASH_MISMATCH" (detail in the tooltip), "—" without one. */
export function otaCell(o: DeviceOta | null | undefined): { text: string; title: string; state: string } {
  if (!o || typeof o !== 'object') return { text: '—', title: '', state: 'none' };
  const state = (o.state ?? '').replace('DEVICE_OTA_STATE_', '').toLowerCase() || 'unspecified';
  const words = state.replace('_', ' ');
  const version = o.image_version ? ` ${o.image_version}` : '';
  const titleParts: string[] = [];
  if (o.image_id) titleParts.push(`image ${o.image_id}${version}`);
  const got = num(o.bytes_received), size = num(o.image_size_bytes);
  let text = words;
  if (state === 'downloading') {
    text = size > 0 ? `downloading ${Math.floor((100 * Math.min(got, size)) / size)} %` : `downloading ${fmtBytes(got)}`;
    titleParts.push(size > 0 ? `${fmtBytes(got)} of ${fmtBytes(size)}` : `${fmtBytes(got)} received`);
  } else if (state === 'failed' || state === 'rolled_back') {
    const err = (o.error ?? '').replace(/^OTA_ERROR_/, '');
    if (err) text = `${words}: ${err}`;
  } else if (state === 'trial' || state === 'ready' || state === 'applied') {
    text = `${words}${version}`;
  }
  if (o.error_detail) titleParts.push(o.error_detail);
  const at = num(o.updated_ms);
  if (at) titleParts.push(`reported ${new Date(at).toLocaleString()}`);
  return { text, title: titleParts.join('; '), state };
}
