// HeightRange: the range of heights (z, metres, site frame) a 3D track had while its geometry
// observed the height, for TagTracker's height hold during sparse-anchor stretches.
//
// The tracker only learns that the geometry has become sparse up to one bucket (2 * init_window_s)
// late, so heights are collected in buckets of that length and committed one bucket late; when the
// track turns sparse, DiscardRecent() drops the uncommitted (possibly already drifting) heights.
// Plain value, no heap; not thread-safe.
#pragma once

#include <cstdint>

#include "core/common/scalar.h"

namespace uwb {

struct HeightRange {
  struct Span {
    Scalar lo = 0;
    Scalar hi = 0;
    bool valid = false;
    void Add(Scalar z) {
      lo = valid && lo < z ? lo : z;
      hi = valid && hi > z ? hi : z;
      valid = true;
    }
    void Merge(const Span& o) {
      if (!o.valid) return;
      Add(o.lo);
      Add(o.hi);
    }
  };

  Span committed;  // heights at least one full bucket old
  Span previous;
  Span current;
  int64_t bucket_start_ns = 0;

  // Record height `z` at `t_ns` (ns, the tracker's time base); `bucket_ns` > 0.
  void Observe(int64_t t_ns, Scalar z, int64_t bucket_ns) {
    if (!current.valid && !previous.valid && !committed.valid) bucket_start_ns = t_ns;
    if (t_ns - bucket_start_ns >= bucket_ns) {
      committed.Merge(previous);
      previous = current;
      current = Span{};
      bucket_start_ns = t_ns;
    }
    current.Add(z);
  }
  void DiscardRecent() {
    previous = Span{};
    current = Span{};
  }
  void Clear() { *this = HeightRange{}; }
};

}  // namespace uwb
