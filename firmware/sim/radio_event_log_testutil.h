// Test utilities for the simulated radio: a RadioEventSink that records every event with the
// simulated time it arrived at, and a channel without randomness (exact timestamps). Tests only.
#pragma once

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "firmware/hal/radio.h"
#include "firmware/sim/event_queue.h"
#include "firmware/sim/medium.h"

namespace uwb::sim {

struct RadioEventLog : hal::RadioEventSink {
  EventQueue* q = nullptr;  // borrowed; its now_ps() stamps each event
  std::vector<std::pair<int64_t, hal::RadioEvent>> events;
  std::function<void(hal::RadioEvent)> on;  // optional: called after recording
  void OnRadioEvent(hal::RadioEvent e) override {
    events.emplace_back(q->now_ps(), e);
    if (on) on(e);
  }
  int Count(hal::RadioEvent e) const {
    int n = 0;
    for (const auto& x : events) n += x.second == e;
    return n;
  }
};

// No noise, no power bias, no fading: every timestamp is exact.
inline ChannelParams QuietChannel() {
  ChannelParams p;
  p.range_noise_m = 0;
  p.power_bias = false;
  p.fading_db = 0;
  p.diag_noise_db = 0;
  p.clock_offset_noise_ppm = 0;
  return p;
}

}  // namespace uwb::sim
