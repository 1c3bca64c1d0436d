// EpochQuality: the per-epoch quality of a tag's track, summed from the MeasurementStatus records of
// the ranges of one epoch (the ranges of one round, or the RANGES.csv rows of a tag that share t_ns).
// The one definition of the quality columns of POSITIONS.csv (docs/formats.md): the tag firmware
// fills it for BoardObserver::OnTrack (so `uwbsim --offline`), `uwbctl replay` for its rows.
//
//   fused            ranges fused (MeasurementResult::kFused)
//   rejected         ranges rejected for any reason (gate, NLOS, implausible, stale, unknown anchor);
//                    kBuffered ranges are neither fused nor rejected
//   nlos             ranges whose power gap exceeded nlos_inflate_db (nlos_suspected; every
//                    kRejectedNlos range is one)
//   mean_test_ratio  mean innovation test ratio of the FUSED ranges (0 when none was fused): how well
//                    the ranges the estimate rests on fit it (1 = at the gate). Gate-rejected ranges
//                    (ratio > 1 by definition) are counted in `rejected`, not averaged in.
//
// Pure, fixed size, no heap; usable on the board. Thread-safety: none (a value type).
#pragma once

#include <cstdint>

#include "core/estimation/tag_tracker.h"

namespace uwb {

struct EpochQuality {
  uint32_t fused = 0;
  uint32_t rejected = 0;
  uint32_t nlos = 0;
  double fused_test_ratio_sum = 0;  // sum of test_ratio over the fused ranges

  // Counts one range's outcome.
  void Add(const MeasurementStatus& status);
  // Mean test_ratio of the fused ranges; 0 when none was fused.
  double mean_test_ratio() const { return fused != 0 ? fused_test_ratio_sum / double(fused) : 0.0; }
};

}  // namespace uwb
