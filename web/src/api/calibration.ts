// Calibration runs (issue 13; proto/uwb/v1/calibration.proto, REST /v1/calibration/runs): the JSON
// shapes, the start request from the page's form, progress text, the list of kept runs, and per
// anchor what the result proposes against today's survey (deltas, the horizontal uncertainty
// ellipse, flags in words).
// Units: metres, DW3000 ticks (15.65 ps, 4.69 mm of light), seconds. Pure functions, no DOM.
import { num } from './json';
import { covarianceEllipse, K_3SIGMA_2D, type Ellipse } from '../math/ellipse';

export type CalibrationStateName =
  | 'CALIBRATION_STATE_UNSPECIFIED'
  | 'CALIBRATION_STATE_PLANNED'
  | 'CALIBRATION_STATE_PUSHING'
  | 'CALIBRATION_STATE_COLLECTING'
  | 'CALIBRATION_STATE_SOLVING'
  | 'CALIBRATION_STATE_DONE'
  | 'CALIBRATION_STATE_FAILED';

/** CalibrationAnchor: current (survey) values, what the run proposes, its quality. */
export interface CalibrationAnchor {
  anchor_id: string;
  device_id: string;
  x_m: number;
  y_m: number;
  z_m: number;
  antenna_delay_ticks: number;
  delay_estimated: boolean;
  delay_error_ticks: number;
  delay_sigma_ticks: number;
  proposed_delay_ticks: number;
  position_estimated: boolean;
  proposed_x_m: number;
  proposed_y_m: number;
  proposed_z_m: number;
  sigma_x_m: number;
  sigma_y_m: number;
  sigma_z_m: number;
  cov_xy_m2?: number;
  has_suspected_displacement: boolean;
  displacement_x_m: number;
  displacement_y_m: number;
  displacement_z_m: number;
  pairs: number;
  rejected_pairs: number;
  residual_rms_m: number;
  max_abs_residual_m: number;
  flags: string[];
  note: string;
  acceptable: boolean;
  accepted: boolean;
}

export interface CalibrationPlan {
  superframe_period_us: number;
  slot_length_us: number;
  initiators: number;
  peers_per_slot: number;
  slots_per_initiator: number;
  ranging_s: number;
  /** Per-tag scheduling only: the tags' slots per superframe during the run and without it. */
  tag_slots?: number;
  tag_slots_normal?: number;
  original_superframe_us?: number;
}

export interface CalibrationRun {
  run_id: number;
  state: CalibrationStateName;
  config_revision: string;
  pairs_heard: number;
  pairs_expected: number;
  slots_done: number;
  slots_per_initiator: number;
  samples: string;
  elapsed_s: number;
  ranging_s: number;
  message: string;
  plan?: CalibrationPlan;
  complete: boolean;
  anchors?: CalibrationAnchor[];
  problems?: string[];
  accepted_revision: string;
  /** Self-survey: the proposals' frame in words (the survey's after alignment, or the constraints'). */
  frame?: string;
  who?: string;
  /** Wall clock, ms since the Unix epoch (int64: a string in the JSON mapping); 0 / absent: not yet. */
  started_at_ms?: string | number;
  finished_at_ms?: string | number;
}

/** GET /v1/calibration/runs: the runs uwbd keeps (the newest 50), newest first. */
export interface ListCalibrationRunsResponse {
  runs?: CalibrationRun[];
}

/** One line of the page's list of kept runs. */
export interface RunListRow {
  runId: number;
  state: string;
  /** "2026-12-22 09:41:07 UTC", or "—". */
  started: string;
  who: string;
  anchors: number;
  acceptable: number;
  accepted: number;
  /** The newest run (uwbd accepts only that one), DONE, with acceptable anchors not accepted yet. */
  canAccept: boolean;
  message: string;
}

/** "2026-12-22 09:41:07 UTC" of a wall-clock ms (UTC), "—" for 0 or absent. */
export function wallText(ms: string | number | undefined): string {
  const v = num(ms);
  if (!(v > 0)) return '—';
  return new Date(v).toISOString().replace('T', ' ').replace(/\.\d+Z$/, ' UTC');
}

/** The list's rows, in the server's order (newest first). */
export function runListRows(runs: CalibrationRun[]): RunListRow[] {
  return runs.map((r, i) => {
    const anchors = r.anchors ?? [];
    const acceptable = anchors.filter((a) => a.acceptable).length;
    const accepted = anchors.filter((a) => a.accepted).length;
    return {
      runId: num(r.run_id),
      state: stateShort(r.state),
      started: wallText(r.started_at_ms),
      who: r.who ?? '',
      anchors: anchors.length,
      acceptable,
      accepted,
      canAccept: i === 0 && r.state === 'CALIBRATION_STATE_DONE' && anchors.some((a) => a.acceptable && !a.accepted),
      message: r.message ?? '',
    };
  });
}

export interface AcceptCalibrationResponse {
  config_revision: string;
  accepted?: string[];
}

/** StartCalibrationRequest as the REST body. */
export interface StartCalibrationRequest {
  rounds: number;
  anchors: string[];
  delays: boolean;
  self_survey: boolean;
  origin: string;
  plus_x: string;
  plus_y: string;
  three_d: boolean;
  timeout_s: number;
  align_to_survey: boolean;
}

/** What the page's start form holds (text as typed). */
export interface StartForm {
  rounds: string;
  /** The anchors ticked as initiators, and every anchor of the survey. */
  initiators: string[];
  allAnchors: string[];
  delays: boolean;
  selfSurvey: boolean;
  origin: string;
  plusX: string;
  plusY: string;
  threeD: boolean;
  /** Self-survey: move the solution onto today's survey (proposals in the site's frame). */
  alignToSurvey: boolean;
  timeoutS: string;
}

/** The request of a filled form, or the first problem in words (naming the field). The server checks
 *  the rest (anchors with a board, frame anchors in the run) and its message is shown as it is. */
export function startRequest(f: StartForm): StartCalibrationRequest | string {
  const rounds = f.rounds.trim() === '' ? 10 : Number(f.rounds);
  if (!Number.isInteger(rounds) || rounds < 1 || rounds > 1000) return `rounds: a whole number 1..1000, got "${f.rounds}"`;
  const timeout = f.timeoutS.trim() === '' ? 0 : Number(f.timeoutS);
  if (!Number.isFinite(timeout) || timeout < 0) return `timeout (s): a number >= 0 (0 = automatic), got "${f.timeoutS}"`;
  if (!f.delays && !f.selfSurvey) return 'choose antenna delays, self-survey or both';
  if (f.initiators.length === 0) return 'initiators: tick at least one anchor';
  if (f.selfSurvey) {
    if (!f.origin || !f.plusX) return 'self-survey: choose the origin anchor and the anchor on +x';
    const frame = [f.origin, f.plusX, f.plusY].filter((s) => s !== '');
    if (new Set(frame).size !== frame.length) return 'self-survey: the origin, +x and +y anchors must differ';
  }
  const all = f.initiators.length === f.allAnchors.length && f.allAnchors.every((a) => f.initiators.includes(a));
  return {
    rounds,
    anchors: all ? [] : [...f.initiators],
    delays: f.delays,
    self_survey: f.selfSurvey,
    origin: f.selfSurvey ? f.origin : '',
    plus_x: f.selfSurvey ? f.plusX : '',
    plus_y: f.selfSurvey ? f.plusY : '',
    three_d: f.selfSurvey && f.threeD,
    timeout_s: timeout,
    align_to_survey: f.selfSurvey && f.alignToSurvey,
  };
}

export function stateShort(s: CalibrationStateName | string): string {
  return String(s).replace('CALIBRATION_STATE_', '').toLowerCase();
}

export function isFinished(s: CalibrationStateName | string): boolean {
  return s === 'CALIBRATION_STATE_DONE' || s === 'CALIBRATION_STATE_FAILED';
}

/** 0..1: pushing 0, collecting by the slowest initiator's slots, solving and done 1. */
export function progressFraction(r: CalibrationRun): number {
  switch (r.state) {
    case 'CALIBRATION_STATE_COLLECTING': {
      const per = num(r.slots_per_initiator);
      return per > 0 ? Math.min(1, num(r.slots_done) / per) : 0;
    }
    case 'CALIBRATION_STATE_SOLVING':
    case 'CALIBRATION_STATE_DONE':
    case 'CALIBRATION_STATE_FAILED':
      return 1;
    default:
      return 0;
  }
}

/** "collecting: 7 of 10 pairs heard, slot 4 / 10, 212 ranges, 2.3 s" */
export function progressText(r: CalibrationRun): string {
  const head = `run ${r.run_id} ${stateShort(r.state)}`;
  const parts = [`${num(r.pairs_heard)} of ${num(r.pairs_expected)} pairs heard`];
  if (num(r.slots_per_initiator) > 0) parts.push(`slot ${num(r.slots_done)} / ${num(r.slots_per_initiator)}`);
  parts.push(`${num(r.samples)} ranges`, `${num(r.elapsed_s).toFixed(1)} s`);
  // Under per-tag scheduling: what the tags keep while the run lasts.
  if (r.plan && num(r.plan.tag_slots_normal) > 0) {
    const sf = num(r.plan.superframe_period_us), was = num(r.plan.original_superframe_us);
    parts.push(`tags keep ${num(r.plan.tag_slots)} of ${num(r.plan.tag_slots_normal)} slots` +
      (was > 0 && sf > was ? ` (superframe ${sf / 1000} ms, was ${was / 1000} ms)` : ''));
  }
  const msg = r.message ? ` — ${r.message}` : '';
  return `${head}: ${parts.join(', ')}${msg}`;
}

/** Words for the result's flags (calibration::FlagNames); `suspect_position` says what it means. */
export const FLAG_TEXT: Record<string, string> = {
  no_data: 'no data',
  no_position: 'no surveyed position',
  suspect_position: 'moved, or wrong survey',
  rejected_pairs: 'rejected pairs',
  low_confidence: 'low confidence',
  few_pairs: 'few pairs',
  no_power_correction: 'no power correction',
  fixed: 'fixed by the frame',
};

export function flagText(flag: string): string {
  return FLAG_TEXT[flag] ?? flag.replace(/_/g, ' ');
}

/** One anchor of a result, compared with today's survey. */
export interface AnchorComparison {
  id: string;
  flags: string[];
  /** Flagged `suspect_position`: the result says "moved, or wrong survey". */
  suspect: boolean;
  delayDelta: number | null;       // proposed - current register, ticks (null: not estimated)
  positionDelta: { dx: number; dy: number; dz: number; horizontal: number } | null;
  /** Horizontal 99.73 % ellipse of the proposed position (k = 3.44), null without a position estimate
   *  or with zero variance (a coordinate fixed by the frame in both x and y). */
  ellipse: Ellipse | null;
  displacement: { dx: number; dy: number; dz: number } | null;
}

export function compareAnchor(a: CalibrationAnchor): AnchorComparison {
  const flags = a.flags ?? [];
  const delayDelta = a.delay_estimated ? num(a.proposed_delay_ticks) - num(a.antenna_delay_ticks) : null;
  let positionDelta: AnchorComparison['positionDelta'] = null;
  let ellipse: Ellipse | null = null;
  if (a.position_estimated) {
    const dx = num(a.proposed_x_m) - num(a.x_m), dy = num(a.proposed_y_m) - num(a.y_m), dz = num(a.proposed_z_m) - num(a.z_m);
    positionDelta = { dx, dy, dz, horizontal: Math.hypot(dx, dy) };
    const sx = num(a.sigma_x_m), sy = num(a.sigma_y_m);
    if (sx > 0 || sy > 0) ellipse = covarianceEllipse(sx * sx, num(a.cov_xy_m2), sy * sy, K_3SIGMA_2D);
  }
  const displacement = a.has_suspected_displacement
    ? { dx: num(a.displacement_x_m), dy: num(a.displacement_y_m), dz: num(a.displacement_z_m) }
    : null;
  return { id: a.anchor_id, flags, suspect: flags.includes('suspect_position'), delayDelta, positionDelta, ellipse, displacement };
}

/** The accept body: every acceptable anchor when all acceptable ones are chosen (empty list, the
 *  server's "all"), else the chosen ids; null when nothing is chosen. */
export function acceptBody(run: CalibrationRun, chosen: string[]): { anchors: string[] } | null {
  if (chosen.length === 0) return null;
  const open = (run.anchors ?? []).filter((a) => a.acceptable && !a.accepted).map((a) => a.anchor_id);
  const all = open.length === chosen.length && open.every((id) => chosen.includes(id));
  return { anchors: all ? [] : [...chosen] };
}

/** The self-survey frame in words, for the note above the result (positions are proposed in it). */
export function frameText(req: Pick<StartCalibrationRequest, 'origin' | 'plus_x' | 'plus_y' | 'three_d'>): string {
  const parts = [`anchor ${req.origin} at x = y = 0`, `anchor ${req.plus_x} on +x`];
  if (req.plus_y) parts.push(`anchor ${req.plus_y} on the +y side`);
  parts.push(req.three_d ? 'heights solved' : 'heights from the survey');
  return parts.join(', ');
}
