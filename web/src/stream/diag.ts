// Per-tag measurement history for the diagnostics charts: the last `capacity` updates' per-anchor
// innovation (range residual, metres) and test ratio (> 1 = outside the gate). Pure, no DOM.
import type { PositionUpdate } from '../api/types';
import { nsToSeconds } from '../api/json';

export interface DiagSample {
  t: number; // seconds since the epoch (gateway time base)
  byAnchor: Map<string, { innovation: number; testRatio: number; result: string }>;
}

export class DiagBuffer {
  private samples: DiagSample[] = [];
  constructor(readonly capacity = 600) {}

  add(u: PositionUpdate): void {
    const byAnchor = new Map<string, { innovation: number; testRatio: number; result: string }>();
    for (const m of u.measurements) {
      byAnchor.set(String(m.anchor_device_id), {
        innovation: Number(m.innovation_m ?? 0),
        testRatio: Number(m.test_ratio ?? 0),
        result: String(m.result ?? ''),
      });
    }
    this.samples.push({ t: nsToSeconds(u.t_ns), byAnchor });
    if (this.samples.length > this.capacity) this.samples.splice(0, this.samples.length - this.capacity);
  }

  get length(): number {
    return this.samples.length;
  }

  /** Anchor device ids seen in the buffer, sorted numerically. */
  anchors(): string[] {
    const s = new Set<string>();
    for (const x of this.samples) for (const k of x.byAnchor.keys()) s.add(k);
    return [...s].sort((a, b) => (BigInt(a) < BigInt(b) ? -1 : BigInt(a) > BigInt(b) ? 1 : 0));
  }

  /** uPlot's aligned data: [times relative to the newest sample (s, <= 0), one series per anchor]
   *  with null where the anchor had no measurement in that update. */
  series(field: 'innovation' | 'testRatio', anchors = this.anchors()): [number[], ...Array<Array<number | null>>] {
    const n = this.samples.length;
    const t0 = n ? this.samples[n - 1].t : 0;
    const xs = this.samples.map((s) => s.t - t0);
    const ys = anchors.map((a) => this.samples.map((s) => s.byAnchor.get(a)?.[field] ?? null));
    return [xs, ...ys];
  }

  /** Count of each measurement result (e.g. "fused", "rejected_gate") per anchor. */
  resultCounts(): Map<string, Map<string, number>> {
    const out = new Map<string, Map<string, number>>();
    for (const s of this.samples)
      for (const [a, m] of s.byAnchor) {
        let r = out.get(a);
        if (!r) out.set(a, (r = new Map()));
        r.set(m.result, (r.get(m.result) ?? 0) + 1);
      }
    return out;
  }
}
