#include "daemon/core/tag_rates.h"

#include <cmath>

namespace uwb {

bool TagRates::SetAsked(uint64_t tag, double hz) {
  if (!std::isfinite(hz) || hz < 0) return false;
  tags_[tag].asked_hz = hz;
  return true;
}

void TagRates::CountEstimate(uint64_t tag) {
  Tag& t = tags_[tag];
  ++t.open;
  t.counting = true;
}

void TagRates::Tick(int64_t mono_ns) {
  if (last_tick_ns_ && mono_ns <= *last_tick_ns_) return;
  const std::optional<int64_t> start = last_tick_ns_;
  last_tick_ns_ = mono_ns;
  for (auto it = tags_.begin(); it != tags_.end();) {
    Tag& t = it->second;
    if (!t.counting) {
      ++it;
      continue;
    }
    if (!start) {
      t.open = 0;  // counted before any tick: no time base
    } else {
      t.buckets.push_back(Bucket{*start, mono_ns, t.open});
      t.in_window += t.open;
      t.open = 0;
    }
    while (t.buckets.size() > 1 && t.buckets.front().start_ns < mono_ns - window_ns_) {
      t.in_window -= t.buckets.front().count;
      t.buckets.pop_front();
    }
    if (t.in_window == 0) {
      t.buckets.clear();
      t.counting = false;
      t.achieved_hz = 0;
      if (t.asked_hz == 0) {
        it = tags_.erase(it);
        continue;
      }
    } else {
      t.achieved_hz = double(t.in_window) * 1e9 / double(mono_ns - t.buckets.front().start_ns);
    }
    ++it;
  }
}

double TagRates::asked_hz(uint64_t tag) const {
  const auto it = tags_.find(tag);
  return it == tags_.end() ? 0 : it->second.asked_hz;
}

double TagRates::achieved_hz(uint64_t tag) const {
  const auto it = tags_.find(tag);
  return it == tags_.end() ? 0 : it->second.achieved_hz;
}

}  // namespace uwb
