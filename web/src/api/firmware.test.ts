import { describe, expect, it } from 'vitest';
import {
  boardText,
  fmtBytes,
  otaCell,
  parseBoardList,
  parseRolloutEvent,
  rolloutActions,
  rolloutFinished,
  rolloutRequest,
  rolloutWatchUrl,
  targetText,
  uploadProblem,
  MAX_IMAGE_BYTES,
  waveFraction,
  waveText,
  wavesProblem,
  type DeviceOta,
  type RolloutBoard,
  type RolloutForm,
  type WaveProgress,
} from './firmware';

const form = (o: Partial<RolloutForm> = {}): RolloutForm => ({
  imageId: '3',
  targetKind: 'role',
  role: 'tag',
  hardwareRevision: '',
  boards: '',
  waves: '1, 10%, 100%',
  maxFailureRatio: '',
  maxAnchorsDown: '',
  startPaused: false,
  ...o,
});

const wave = (o: Partial<WaveProgress> = {}): WaveProgress => ({
  wave: 1, boards: 10, queued: 0, in_progress: 0, succeeded: 0, failed: 0, skipped: 0, started: false, finished: false, ...o,
});

const ota = (o: Partial<DeviceOta> = {}): DeviceOta => ({
  state: 'DEVICE_OTA_STATE_IDLE', image_id: 0, image_version: '', bytes_received: 0, image_size_bytes: 0,
  error: '', error_detail: '', running_version: '0.1.0', updated_ms: '0', ...o,
});

describe('fmtBytes', () => {
  it('uses B, KiB and MiB', () => {
    expect(fmtBytes(812)).toBe('812 B');
    expect(fmtBytes(4096)).toBe('4.0 KiB');
    expect(fmtBytes(1.5 * 1024 * 1024)).toBe('1.50 MiB');
    expect(fmtBytes(NaN)).toBe('0 B');
  });
});

describe('uploadProblem', () => {
  it('refuses files that cannot be an image before sending them', () => {
    expect(uploadProblem('a.uwbi', 4256)).toBeNull();
    expect(uploadProblem('a.uwbi', MAX_IMAGE_BYTES)).toBeNull();
    expect(uploadProblem('big.bin', MAX_IMAGE_BYTES + 1)).toBe('big.bin: 16777377 bytes, above the gateway\'s limit of 16777376 bytes (160 + 16 MiB)');
    expect(uploadProblem('empty', 0)).toMatch(/^empty: 0 bytes is not a firmware image/);
  });
});

describe('wavesProblem (the server ParseWaves rules)', () => {
  it('accepts counts and growing percentages, and empty (the default)', () => {
    expect(wavesProblem('1,10%,100%')).toBeNull();
    expect(wavesProblem(' 1 , 10% , 100% ')).toBeNull();
    expect(wavesProblem('2, 50, 100%')).toBeNull();
    expect(wavesProblem('')).toBeNull();
  });
  it('names the bad item', () => {
    expect(wavesProblem('1,,100%')).toBe('waves[1] "": empty');
    expect(wavesProblem('0,100%')).toMatch(/^waves\[0\] "0": a board count must be 1\.\.1000000/);
    expect(wavesProblem('1,150%')).toBe('waves[1] "150%": a percentage must be in (0, 100]');
    expect(wavesProblem('50%,10%')).toBe('waves[1] "10%": percentages are cumulative and must grow');
    expect(wavesProblem('1,x%')).toMatch(/waves\[1\] "x%": a percentage/);
    expect(wavesProblem('-1')).toMatch(/a board count/);
  });
});

describe('parseBoardList', () => {
  it('takes hex and decimal ids separated by commas, spaces or lines, once each', () => {
    expect(parseBoardList('0xdeca000000000001, 0x2\n3 0x2')).toEqual(['0xdeca000000000001', '0x0000000000000002', '0x0000000000000003']);
  });
  it('names a bad id and refuses an empty list', () => {
    expect(parseBoardList('0x1, 0xfoo')).toBe('boards[1] "0xfoo": not a board id (0x and 1..16 hex digits, or decimal)');
    expect(parseBoardList('0x12345678901234567')).toMatch(/^boards\[0\]/);
    expect(parseBoardList('  ')).toBe('boards: name at least one board id');
  });
});

describe('rolloutRequest', () => {
  it('builds the CreateRolloutRequest of each target kind', () => {
    expect(rolloutRequest(form())).toEqual({ image_id: 3, target: { role: 'tag' }, waves: '1, 10%, 100%' });
    expect(rolloutRequest(form({ targetKind: 'hardware_revision', hardwareRevision: ' 01 ', maxFailureRatio: '0.25', maxAnchorsDown: '2', startPaused: true })))
      .toEqual({ image_id: 3, target: { hardware_revision: '1' }, waves: '1, 10%, 100%', max_failure_ratio: 0.25, max_anchors_down: 2, start_paused: true });
    expect(rolloutRequest(form({ targetKind: 'boards', boards: '0x1 0x2', waves: '' })))
      .toEqual({ image_id: 3, target: { boards: { board_ids: ['0x0000000000000001', '0x0000000000000002'] } }, waves: '' });
    expect(rolloutRequest(form({ maxFailureRatio: '0' }))).toMatchObject({ max_failure_ratio: 0 });
  });
  it('names the bad field', () => {
    expect(rolloutRequest(form({ imageId: '' }))).toBe('Image: choose an uploaded image');
    expect(rolloutRequest(form({ role: 'gateway' }))).toBe('Target role: "tag" or "anchor"');
    expect(rolloutRequest(form({ targetKind: 'hardware_revision', hardwareRevision: 'B1' }))).toBe('Target hardware revision "B1": a number 0..65535');
    expect(rolloutRequest(form({ targetKind: 'boards', boards: 'zz' }))).toMatch(/^Target boards\[0\] "zz"/);
    expect(rolloutRequest(form({ waves: '10%,5%' }))).toBe('Waves: waves[1] "5%": percentages are cumulative and must grow');
    expect(rolloutRequest(form({ maxFailureRatio: '1.5' }))).toMatch(/^Max failure ratio "1.5": a number from 0 to 1/);
    expect(rolloutRequest(form({ maxFailureRatio: 'ten' }))).toMatch(/^Max failure ratio "ten"/);
    expect(rolloutRequest(form({ maxAnchorsDown: '0' }))).toMatch(/^Max anchors down "0"/);
  });
});

describe('rolloutActions', () => {
  it('enables pause, resume and abort as the server allows them', () => {
    expect(rolloutActions('ROLLOUT_STATE_RUNNING')).toEqual({ pause: true, resume: false, abort: true });
    expect(rolloutActions('ROLLOUT_STATE_PAUSED')).toEqual({ pause: false, resume: true, abort: true });
    expect(rolloutActions('ROLLOUT_STATE_PENDING')).toEqual({ pause: true, resume: true, abort: true });
    expect(rolloutActions('ROLLOUT_STATE_HALTED')).toEqual({ pause: false, resume: false, abort: true });
    expect(rolloutActions('ROLLOUT_STATE_ABORTED')).toEqual({ pause: false, resume: false, abort: false });
    expect(rolloutActions('ROLLOUT_STATE_COMPLETED')).toEqual({ pause: false, resume: false, abort: false });
  });
  it('knows the final states', () => {
    expect(['ROLLOUT_STATE_HALTED', 'ROLLOUT_STATE_ABORTED', 'ROLLOUT_STATE_COMPLETED'].every(rolloutFinished)).toBe(true);
    expect(['ROLLOUT_STATE_RUNNING', 'ROLLOUT_STATE_PAUSED', 'ROLLOUT_STATE_PENDING'].some(rolloutFinished)).toBe(false);
  });
});

describe('wave progress', () => {
  it('counts finished boards (succeeded, failed, skipped) against the wave size', () => {
    expect(waveFraction(wave({ succeeded: 3, failed: 1, skipped: 1, in_progress: 5 }))).toBe(0.5);
    expect(waveFraction(wave({ boards: 0 }))).toBe(1);
    expect(waveFraction(wave({ boards: 2, succeeded: 2 }))).toBe(1);
  });
  it('says the counts that are not zero', () => {
    expect(waveText(wave({ wave: 2, started: true, succeeded: 3, failed: 1, in_progress: 2, queued: 4 })))
      .toBe('wave 2 (running): 3 of 10 succeeded, 1 failed, 2 in progress, 4 queued');
    expect(waveText(wave({ boards: 1, succeeded: 1, started: true, finished: true }))).toBe('wave 1 (done): 1 of 1 succeeded');
    expect(waveText(wave({ boards: 5, queued: 5 }))).toBe('wave 1 (waiting): 0 of 5 succeeded, 5 queued');
  });
});

describe('texts', () => {
  const b = (o: Partial<RolloutBoard>): RolloutBoard => ({
    board_id: '0x0000000000000001', wave: 1, anchor: false, site_id: '0', state: 'BOARD_ROLLOUT_STATE_QUEUED', reason: '',
    from_version: '0.1.0', bytes_received: 0, updated_at_ms: '0', ...o,
  });
  it('a board with its bytes or its failure reason', () => {
    expect(boardText(b({ state: 'BOARD_ROLLOUT_STATE_DOWNLOADING', bytes_received: 2048 }))).toBe('downloading 2.0 KiB');
    expect(boardText(b({ state: 'BOARD_ROLLOUT_STATE_FAILED', reason: 'signature: untrusted signer' }))).toBe('failed: signature: untrusted signer');
    expect(boardText(b({ state: 'BOARD_ROLLOUT_STATE_ROLLED_BACK', reason: 'health_check: no ranging' }))).toBe('rolled back: health_check: no ranging');
    expect(boardText(b({ state: 'BOARD_ROLLOUT_STATE_SUCCEEDED', reason: 'ignored' }))).toBe('succeeded');
  });
  it('a target', () => {
    expect(targetText({ role: 'anchor' })).toBe('role anchor');
    expect(targetText({ hardware_revision: '1' })).toBe('hardware revision 1');
    expect(targetText({ boards: { board_ids: ['0x1', '0x2'] } })).toBe('2 boards');
    expect(targetText(null)).toBe('—');
  });
  it('a watch frame and the watch URL', () => {
    expect(parseRolloutEvent('{"seq":"0","rollout_id":4,"board_id":"0x0000000000000002","at_ms":"5","state":"trial","detail":""}'))
      .toEqual({ seq: '0', rollout_id: 4, board_id: '0x0000000000000002', at_ms: '5', state: 'trial', detail: '' });
    expect(parseRolloutEvent('{"rollout_id":0}')).toBeNull();
    expect(parseRolloutEvent('nope')).toBeNull();
    expect(rolloutWatchUrl({ protocol: 'https:', host: 'h:1' }, 'a+b')).toBe('wss://h:1/v1/rollouts:watch?id=0&access_token=a%2Bb');
  });
});

describe('otaCell (Devices page)', () => {
  it('"—" without an OtaStatus', () => {
    expect(otaCell(undefined)).toEqual({ text: '—', title: '', state: 'none' });
    expect(otaCell(null).text).toBe('—');
  });
  it('a download in percent of a known size, in bytes otherwise', () => {
    const c = otaCell(ota({ state: 'DEVICE_OTA_STATE_DOWNLOADING', image_id: 2, image_version: '0.2.0', bytes_received: 37 * 41, image_size_bytes: 100 * 41 }));
    expect(c.text).toBe('downloading 37 %');
    expect(c.state).toBe('downloading');
    expect(c.title).toContain('image 2 0.2.0');
    expect(otaCell(ota({ state: 'DEVICE_OTA_STATE_DOWNLOADING', bytes_received: 999, image_size_bytes: 1000 })).text).toBe('downloading 99 %');
    expect(otaCell(ota({ state: 'DEVICE_OTA_STATE_DOWNLOADING', bytes_received: 2048 })).text).toBe('downloading 2.0 KiB');
  });
  it('a failure with its error, the detail in the tooltip', () => {
    const c = otaCell(ota({ state: 'DEVICE_OTA_STATE_FAILED', error: 'HASH_MISMATCH', error_detail: 'payload sha256 differs', updated_ms: '1700000000000' }));
    expect(c.text).toBe('failed: HASH_MISMATCH');
    expect(c.title).toContain('payload sha256 differs');
    expect(otaCell(ota({ state: 'DEVICE_OTA_STATE_ROLLED_BACK', error: 'OTA_ERROR_HEALTH_CHECK' })).text).toBe('rolled back: HEALTH_CHECK');
    expect(otaCell(ota({ state: 'DEVICE_OTA_STATE_FAILED' })).text).toBe('failed');
  });
  it('other states in words, with the image version where it matters', () => {
    expect(otaCell(ota()).text).toBe('idle');
    expect(otaCell(ota({ state: 'DEVICE_OTA_STATE_TRIAL', image_version: '0.2.0' })).text).toBe('trial 0.2.0');
    expect(otaCell(ota({ state: 'DEVICE_OTA_STATE_VERIFYING' })).text).toBe('verifying');
  });
});
