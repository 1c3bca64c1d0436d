// Helpers of the end-to-end simulator tests: scenarios from text and a BoardObserver that keeps
// what the tags measured. Host-only, test-only.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "firmware/app/board_observer.h"
#include "firmware/sim/scenario.h"

namespace uwb::testing {

inline sim::Scenario ScenarioFromText(const std::string& toml) {
  sim::ScenarioOrError s = sim::ParseScenario(toml, "test.toml");
  if (!s.ok()) {
    ADD_FAILURE() << s.error().ToString();
    return {};
  }
  return s.scenario();
}

inline sim::Scenario ScenarioFromFile(const std::string& path) {
  sim::ScenarioOrError s = sim::LoadScenario(path);
  if (!s.ok()) {
    ADD_FAILURE() << s.error().ToString();
    return {};
  }
  return s.scenario();
}

struct RecordedRange {
  int64_t t_ns;
  uint16_t tag, anchor;
  double range_m, raw_range_m, tof_ticks, reply_ticks, clock_offset_ppm, rx_dbm;
};
struct RecordedTrack {
  uint16_t tag;
  TrackState state;
};

class RecordingObserver final : public BoardObserver {
 public:
  void OnRound(uint16_t tag, const RoundResult& r, const float* corrected, int64_t t_ns, int64_t start,
               int64_t end) override {
    round_ms.push_back(double(end - start) * 1e-6);
    if (!r.has_ranges) return;
    ++rounds;
    for (size_t i = 0; i < r.count; ++i) {
      const RangeSample& s = r.samples[i];
      if (s.status != SampleStatus::kOk) {
        ++missing;
        continue;
      }
      ranges.push_back({t_ns, tag, s.anchor, double(corrected[i]), s.range_m, s.tof_ticks,
                        s.reply_ticks, double(s.clock_offset_ppm), double(s.rx_dbm)});
    }
  }
  void OnTrack(uint16_t tag, const TrackState& state, const EpochQuality&) override {
    tracks.push_back({tag, state});
  }
  std::vector<double> round_ms;
  std::vector<RecordedRange> ranges;
  std::vector<RecordedTrack> tracks;
  uint64_t rounds = 0, missing = 0;
};

}  // namespace uwb::testing
