// A tag's asked and achieved position rates (positions.proto PositionUpdate.asked_rate_hz /
// achieved_rate_hz, issue 12) as the tag list and the marker tooltip show them. Pure.

/** Achieved below this share of the asked rate is shown as short. */
export const SHORT_SHARE = 0.95;

const hz = (v: number) => (v >= 10 ? v.toFixed(1) : v.toFixed(2));

export interface RateText {
  /** e.g. "9.60 / 10.0 Hz", or "9.60 Hz" when no rate is asked. */
  text: string;
  /** Long form for a tooltip. */
  title: string;
  /** Asked, and achieved less than 95 % of it. */
  short: boolean;
}

export function rateText(asked: number, achieved: number): RateText {
  const a = Number.isFinite(asked) && asked > 0 ? asked : 0;
  const got = Number.isFinite(achieved) && achieved > 0 ? achieved : 0;
  const window = 'server estimates per second over the last 5 s';
  if (a === 0) return { text: `${hz(got)} Hz`, title: `Achieved ${hz(got)} Hz (${window}); no rate asked by the scheduler`, short: false };
  const short = got < SHORT_SHARE * a;
  return {
    text: `${hz(got)} / ${hz(a)} Hz`,
    title: `Achieved ${hz(got)} Hz of ${hz(a)} Hz asked (${window})${short ? ': below the asked rate' : ''}`,
    short,
  };
}
