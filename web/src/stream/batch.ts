// Batching of live updates for rendering, and loss accounting. Pure logic; the scheduler is injected
// (requestAnimationFrame in the page, a manual queue in tests). Main thread only.
import type { PositionUpdate } from '../api/types';
import { num, nsToSeconds } from '../api/json';

/** Collects items and hands them to `sink` at most once per scheduled frame, and no sooner than
 *  `minIntervalMs` after the previous hand-over (a frame that comes too early is skipped and the next
 *  one scheduled), so that a busy stream costs one render per interval, not one per item. */
export class FrameBatcher<T> {
  private pending: T[] = [];
  private scheduled = false;
  private lastFlush = -Infinity;

  constructor(
    private readonly schedule: (cb: () => void) => void,
    private readonly sink: (batch: T[]) => void,
    private readonly minIntervalMs = 0,
    private readonly now: () => number = () => performance.now(),
  ) {}

  push(item: T): void {
    this.pending.push(item);
    if (!this.scheduled) {
      this.scheduled = true;
      this.schedule(() => this.onFrame());
    }
  }

  private onFrame(): void {
    if (this.minIntervalMs > 0 && this.now() - this.lastFlush < this.minIntervalMs) {
      this.schedule(() => this.onFrame());
      return;
    }
    this.flush();
  }

  /** Hands the pending items to the sink now (also what a due frame does). */
  flush(): void {
    this.scheduled = false;
    if (this.pending.length === 0) return;
    this.lastFlush = this.now();
    const batch = this.pending;
    this.pending = [];
    this.sink(batch);
  }

  get size(): number {
    return this.pending.length;
  }
}

/** The newest update of each tag in a batch (later entries win), in first-seen order. */
export function latestPerTag(batch: readonly PositionUpdate[]): Map<string, PositionUpdate> {
  const m = new Map<string, PositionUpdate>();
  for (const u of batch) m.set(u.tag_id, u);
  return m;
}

/** Reconnect delay in ms: base * 2^attempt capped at max, times a jitter factor in [0.5, 1). */
export function backoffMs(attempt: number, random: () => number = Math.random, baseMs = 500, maxMs = 10000): number {
  const d = Math.min(maxMs, baseMs * Math.pow(2, Math.max(0, attempt)));
  return Math.round(d * (0.5 + 0.5 * random()));
}

/** Per-tag arrival accounting: update count, update rate over a sliding window, and gaps (an interval
 *  longer than `gapFactor` times the median of the recent intervals). */
export class TagRate {
  private times: number[] = []; // seconds, gateway time base
  private intervals: number[] = [];
  count = 0;
  gaps = 0;
  longestGapS = 0;

  constructor(
    private readonly windowS = 5,
    private readonly gapFactor = 3,
  ) {}

  add(tSeconds: number): void {
    this.count++;
    const last = this.times.length ? this.times[this.times.length - 1] : undefined;
    if (last !== undefined) {
      const dt = tSeconds - last;
      if (dt > 0) {
        if (this.intervals.length >= 5) {
          const med = median(this.intervals);
          if (dt > this.gapFactor * med) {
            this.gaps++;
            this.longestGapS = Math.max(this.longestGapS, dt);
          }
        }
        this.intervals.push(dt);
        if (this.intervals.length > 50) this.intervals.shift();
      }
    }
    this.times.push(tSeconds);
    while (this.times.length > 2 && this.times[0] < tSeconds - this.windowS) this.times.shift();
  }

  /** Updates per second over the window ending at the newest update (0 with fewer than two). */
  rateHz(): number {
    if (this.times.length < 2) return 0;
    const span = this.times[this.times.length - 1] - this.times[0];
    return span > 0 ? (this.times.length - 1) / span : 0;
  }
}

export function median(v: readonly number[]): number {
  if (v.length === 0) return 0;
  const s = [...v].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
}

/** Stream-wide accounting: messages received, lost by the server for this slow client
 *  (dropped_before), malformed frames, reconnects; and per-tag rates and gaps. */
export class StreamStats {
  received = 0;
  dropped = 0;
  malformed = 0;
  /** What was wrong with the last malformed frame. */
  lastMalformed = '';
  reconnects = 0;
  readonly tags = new Map<string, TagRate>();

  add(u: PositionUpdate): void {
    this.received++;
    this.dropped += num(u.dropped_before);
    let r = this.tags.get(u.tag_id);
    if (!r) {
      r = new TagRate();
      this.tags.set(u.tag_id, r);
    }
    r.add(nsToSeconds(u.t_ns));
  }
}
