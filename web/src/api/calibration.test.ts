import { describe, expect, it } from 'vitest';
import {
  acceptBody,
  compareAnchor,
  flagText,
  progressFraction,
  progressText,
  runListRows,
  startRequest,
  type CalibrationAnchor,
  type CalibrationRun,
  type StartForm,
} from './calibration';
import { K_3SIGMA_2D } from '../math/ellipse';

const form = (o: Partial<StartForm> = {}): StartForm => ({
  rounds: '10',
  initiators: ['A', 'B', 'C'],
  allAnchors: ['A', 'B', 'C'],
  delays: true,
  selfSurvey: false,
  origin: '',
  plusX: '',
  plusY: '',
  threeD: false,
  alignToSurvey: true,
  timeoutS: '',
  ...o,
});

const anchor = (o: Partial<CalibrationAnchor> = {}): CalibrationAnchor => ({
  anchor_id: 'A', device_id: '0x0000000000000002', x_m: 1, y_m: 2, z_m: 3, antenna_delay_ticks: 16385,
  delay_estimated: true, delay_error_ticks: 20, delay_sigma_ticks: 0.8, proposed_delay_ticks: 16395,
  position_estimated: false, proposed_x_m: 1, proposed_y_m: 2, proposed_z_m: 3, sigma_x_m: 0, sigma_y_m: 0,
  sigma_z_m: 0, cov_xy_m2: 0, has_suspected_displacement: false, displacement_x_m: 0, displacement_y_m: 0,
  displacement_z_m: 0, pairs: 4, rejected_pairs: 0, residual_rms_m: 0.004, max_abs_residual_m: 0.007, flags: [],
  note: '', acceptable: true, accepted: false, ...o,
});

describe('startRequest', () => {
  it('every anchor ticked sends the empty list (the server: every anchor of the config)', () => {
    const r = startRequest(form());
    expect(r).toEqual({ rounds: 10, anchors: [], delays: true, self_survey: false, origin: '', plus_x: '', plus_y: '', three_d: false, timeout_s: 0, align_to_survey: false });
  });
  it('a subset of initiators and the self-survey frame', () => {
    const r = startRequest(form({ initiators: ['A', 'C'], selfSurvey: true, origin: 'A', plusX: 'B', plusY: 'C', threeD: true, timeoutS: '30', rounds: '20' }));
    expect(r).toMatchObject({ rounds: 20, anchors: ['A', 'C'], self_survey: true, origin: 'A', plus_x: 'B', plus_y: 'C', three_d: true, timeout_s: 30, align_to_survey: true });
    expect(startRequest(form({ selfSurvey: true, origin: 'A', plusX: 'B', alignToSurvey: false }))).toMatchObject({ align_to_survey: false });
  });
  it('names the bad field', () => {
    expect(startRequest(form({ rounds: '0' }))).toMatch(/^rounds: a whole number 1..1000, got "0"/);
    expect(startRequest(form({ rounds: '2.5' }))).toMatch(/^rounds/);
    expect(startRequest(form({ timeoutS: '-1' }))).toMatch(/^timeout/);
    expect(startRequest(form({ delays: false }))).toMatch(/delays, self-survey or both/);
    expect(startRequest(form({ initiators: [] }))).toMatch(/^initiators/);
    expect(startRequest(form({ selfSurvey: true, origin: 'A' }))).toMatch(/origin anchor and the anchor on \+x/);
    expect(startRequest(form({ selfSurvey: true, origin: 'A', plusX: 'A' }))).toMatch(/must differ/);
  });
});

describe('progress', () => {
  const run = (o: Partial<CalibrationRun>): CalibrationRun => ({
    run_id: 3, state: 'CALIBRATION_STATE_COLLECTING', config_revision: '9', pairs_heard: 7, pairs_expected: 10,
    slots_done: 4, slots_per_initiator: 10, samples: '212', elapsed_s: 2.34, ranging_s: 2, message: '',
    complete: false, accepted_revision: '0', ...o,
  });
  it('collecting goes by the slowest initiator', () => {
    expect(progressFraction(run({}))).toBeCloseTo(0.4);
    expect(progressText(run({}))).toBe('run 3 collecting: 7 of 10 pairs heard, slot 4 / 10, 212 ranges, 2.3 s');
  });
  it('pushing is 0, done and failed are 1 and carry the message', () => {
    expect(progressFraction(run({ state: 'CALIBRATION_STATE_PUSHING' }))).toBe(0);
    expect(progressFraction(run({ state: 'CALIBRATION_STATE_FAILED', message: 'no inter-anchor range arrived' }))).toBe(1);
    expect(progressText(run({ state: 'CALIBRATION_STATE_FAILED', message: 'no range' }))).toMatch(/failed: .* — no range$/);
  });
  it('under per-tag scheduling says what the tags keep (and a stretched superframe)', () => {
    const plan = { superframe_period_us: 100000, slot_length_us: 6700, initiators: 5, peers_per_slot: 4, slots_per_initiator: 10, ranging_s: 1 };
    expect(progressText(run({ plan: { ...plan, tag_slots: 31, tag_slots_normal: 48, original_superframe_us: 100000 } })))
      .toBe('run 3 collecting: 7 of 10 pairs heard, slot 4 / 10, 212 ranges, 2.3 s, tags keep 31 of 48 slots');
    expect(progressText(run({ plan: { ...plan, superframe_period_us: 192000, tag_slots: 48, tag_slots_normal: 48, original_superframe_us: 100000 } })))
      .toMatch(/tags keep 48 of 48 slots \(superframe 192 ms, was 100 ms\)$/);
    expect(progressText(run({ plan }))).not.toMatch(/tags keep/);
  });
});

describe('compareAnchor', () => {
  it('delay delta, no position without a self-survey', () => {
    const c = compareAnchor(anchor());
    expect(c.delayDelta).toBe(10);
    expect(c.positionDelta).toBeNull();
    expect(c.ellipse).toBeNull();
    expect(c.suspect).toBe(false);
  });
  it('position delta and the 3-sigma ellipse of the covariance', () => {
    const c = compareAnchor(anchor({ position_estimated: true, proposed_x_m: 1.03, proposed_y_m: 1.96, sigma_x_m: 0.02, sigma_y_m: 0.01, cov_xy_m2: 0 }));
    expect(c.positionDelta!.dx).toBeCloseTo(0.03);
    expect(c.positionDelta!.horizontal).toBeCloseTo(0.05);
    expect(c.ellipse!.a).toBeCloseTo(0.02 * K_3SIGMA_2D);
    expect(c.ellipse!.b).toBeCloseTo(0.01 * K_3SIGMA_2D);
    expect(c.ellipse!.angle).toBeCloseTo(0);
    // Correlated: the major axis tilts towards +x+y.
    const t = compareAnchor(anchor({ position_estimated: true, sigma_x_m: 0.02, sigma_y_m: 0.02, cov_xy_m2: 0.0003 }));
    expect(t.ellipse!.angle).toBeCloseTo(Math.PI / 4);
    // The frame origin: x and y fixed, no ellipse.
    expect(compareAnchor(anchor({ position_estimated: true })).ellipse).toBeNull();
  });
  it('a moved anchor is suspect, with its displacement, and the flag reads so', () => {
    const c = compareAnchor(anchor({ flags: ['suspect_position'], has_suspected_displacement: true, displacement_y_m: -0.5, acceptable: false }));
    expect(c.suspect).toBe(true);
    expect(c.displacement).toEqual({ dx: 0, dy: -0.5, dz: 0 });
    expect(flagText('suspect_position')).toBe('moved, or wrong survey');
    expect(flagText('something_new')).toBe('something new');
  });
});

describe('acceptBody', () => {
  const r = {
    anchors: [anchor({ anchor_id: 'A' }), anchor({ anchor_id: 'B' }), anchor({ anchor_id: 'C', acceptable: false }), anchor({ anchor_id: 'D', accepted: true })],
  } as CalibrationRun;
  it('every open acceptable anchor is "all"; a subset is listed; nothing is null', () => {
    expect(acceptBody(r, ['B', 'A'])).toEqual({ anchors: [] });
    expect(acceptBody(r, ['B'])).toEqual({ anchors: ['B'] });
    expect(acceptBody(r, [])).toBeNull();
  });
});

describe('runListRows', () => {
  const run = (o: Partial<CalibrationRun>): CalibrationRun => ({
    run_id: 1, state: 'CALIBRATION_STATE_DONE', config_revision: '3', pairs_heard: 10, pairs_expected: 10, slots_done: 10,
    slots_per_initiator: 10, samples: '200', elapsed_s: 1.3, ranging_s: 1, message: '', complete: true, accepted_revision: '0',
    ...o,
  });

  it('one row per kept run, newest first as listed, with counts, who and the UTC start', () => {
    const rows = runListRows([
      run({ run_id: 9, who: 'alice', started_at_ms: '1766396467000', anchors: [anchor({ anchor_id: 'A' }), anchor({ anchor_id: 'B', acceptable: false })] }),
      run({ run_id: 7, state: 'CALIBRATION_STATE_FAILED', message: 'uwbd restarted during the run', anchors: [] }),
    ]);
    expect(rows.map((r) => r.runId)).toEqual([9, 7]);
    expect(rows[0]).toMatchObject({ state: 'done', who: 'alice', anchors: 2, acceptable: 1, accepted: 0, canAccept: true });
    expect(rows[0].started).toBe('2025-12-22 09:41:07 UTC');
    expect(rows[1]).toMatchObject({ state: 'failed', started: '—', canAccept: false, message: 'uwbd restarted during the run' });
  });

  it('only the newest DONE run with an open acceptable anchor can be accepted', () => {
    const rows = runListRows([
      run({ run_id: 5, anchors: [anchor({ accepted: true })] }),
      run({ run_id: 4, anchors: [anchor()] }),
    ]);
    expect(rows.map((r) => r.canAccept)).toEqual([false, false]);
    expect(runListRows([run({ run_id: 4, anchors: [anchor()] })])[0].canAccept).toBe(true);
    expect(runListRows([run({ state: 'CALIBRATION_STATE_COLLECTING', anchors: [anchor()] })])[0].canAccept).toBe(false);
  });
});
