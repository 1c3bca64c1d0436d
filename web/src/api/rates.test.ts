import { describe, expect, it } from 'vitest';
import { rateText } from './rates';
import { parsePositionUpdate } from './json';

describe('tag rates', () => {
  it('shows achieved over asked, short below 95 % of the asked rate', () => {
    expect(rateText(10, 9.6)).toEqual({ text: '9.60 / 10.0 Hz', title: 'Achieved 9.60 Hz of 10.0 Hz asked (server estimates per second over the last 5 s)', short: false });
    expect(rateText(10, 9.4).short).toBe(true);
    expect(rateText(10, 9.4).title).toContain('below the asked rate');
    expect(rateText(1, 1).short).toBe(false);
  });

  it('without an asked rate shows the achieved one only; bad values read 0', () => {
    expect(rateText(0, 12.3).text).toBe('12.3 Hz');
    expect(rateText(0, 12.3).short).toBe(false);
    expect(rateText(NaN, -1).text).toBe('0.00 Hz');
  });

  it('the stream frame carries both rates (absent: 0)', () => {
    const u = parsePositionUpdate('{"tag_id":"0x00000000000000a1","asked_rate_hz":10,"achieved_rate_hz":9.8}');
    expect(u.asked_rate_hz).toBe(10);
    expect(u.achieved_rate_hz).toBe(9.8);
    const old = parsePositionUpdate('{"tag_id":"0x00000000000000a1"}');
    expect(old.asked_rate_hz).toBe(0);
    expect(old.achieved_rate_hz).toBe(0);
  });
});
