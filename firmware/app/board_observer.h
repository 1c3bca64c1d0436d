// BoardObserver: optional hooks through which a host platform (the simulator, tests) watches what
// the firmware measures, without going through the gateway protocol. Never needed on hardware.
// Called synchronously from the firmware's execution context; implementations must not call back
// into the board.
#pragma once

#include <cstdint>

#include "core/estimation/epoch_quality.h"
#include "core/estimation/tag_tracker.h"
#include "firmware/app/tag_ranging.h"

namespace uwb {

class BoardObserver {
 public:
  // A ranging round ended. `result` holds ranges (if any) measured at `ranges_t_ns` (board clock,
  // the poll of the round they belong to); `range_m` values in `corrected_m` are what went to the
  // EKF (power-bias corrected). The round itself ran over [round_start_ns, round_end_ns].
  virtual void OnRound(uint16_t tag, const RoundResult& result, const float* corrected_m,
                       int64_t ranges_t_ns, int64_t round_start_ns, int64_t round_end_ns) = 0;
  // The tag's EKF after the round's ranges were fused (only while it has a fix); `quality` sums the
  // round's ranges (core/estimation/epoch_quality.h).
  virtual void OnTrack(uint16_t tag, const TrackState& state, const EpochQuality& quality) = 0;

 protected:
  ~BoardObserver() = default;
};

}  // namespace uwb
