// TagRates: each tag's asked position rate (what the gateway's scheduler plans for it, SetAsked)
// and its achieved rate (server estimates per second over a sliding window, default 5 s).
//
// Measurement: CountEstimate() (no time: it runs per RangeReport) adds to the tag's open bucket;
// Tick(mono_ns) closes the open bucket of every counting tag at that time. The achieved rate is
//   (estimates in the closed buckets) / (mono_ns of this tick - start of the oldest bucket kept)
// where buckets starting more than `window_ns` before the tick are dropped (the newest is always
// kept). Window granularity is therefore the tick period (GatewayCore ticks TagTracking every
// 200 ms): the window spans (window - tick, window]; the count in it is exact. A tag's first bucket
// starts at the tick before its first estimate, so a new tag reads its real rate within one tick,
// not a ramp over the window. Estimates counted before the first Tick have no time base and are
// dropped. A tag with no estimate left in the window reads 0 and holds no buckets.
// Units: Hz; time: monotonic ns (Now::mono_ns; a tick not after the previous one is ignored).
// Memory: per counting tag at most window / tick-period buckets (25 at 5 s / 200 ms), 24 B each.
// Thread-safety: none; the core thread only.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <unordered_map>

namespace uwb {

class TagRates {
 public:
  static constexpr int64_t kDefaultWindowNs = 5'000'000'000;

  explicit TagRates(int64_t window_ns = kDefaultWindowNs) : window_ns_(window_ns > 0 ? window_ns : kDefaultWindowNs) {}

  // The rate asked of `tag`, Hz: finite and >= 0 (0 = none asked). Returns false and keeps the old
  // value for anything else (NaN, infinity, negative).
  bool SetAsked(uint64_t tag, double hz);
  // One server estimate of `tag` since the last Tick.
  void CountEstimate(uint64_t tag);
  // Closes the open buckets at `mono_ns` and recomputes every achieved rate.
  void Tick(int64_t mono_ns);
  // Drops everything about `tag` (asked and achieved).
  void Forget(uint64_t tag) { tags_.erase(tag); }

  // 0 for an unknown tag.
  double asked_hz(uint64_t tag) const;
  double achieved_hz(uint64_t tag) const;
  // Tags with an asked rate or a counting window.
  size_t size() const { return tags_.size(); }
  int64_t window_ns() const { return window_ns_; }

 private:
  struct Bucket {
    int64_t start_ns = 0;  // previous tick
    int64_t end_ns = 0;    // the tick that closed it
    uint32_t count = 0;
  };
  struct Tag {
    double asked_hz = 0;
    double achieved_hz = 0;
    uint32_t open = 0;             // estimates since the last tick
    bool counting = false;         // has buckets or an open count
    uint64_t in_window = 0;        // sum of buckets[].count
    std::deque<Bucket> buckets;    // oldest first, contiguous
  };

  int64_t window_ns_;
  std::optional<int64_t> last_tick_ns_;
  std::unordered_map<uint64_t, Tag> tags_;
};

}  // namespace uwb
