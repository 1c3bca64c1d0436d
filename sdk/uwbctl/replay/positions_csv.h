// POSITIONS.csv rows (docs/formats.md): the one writer of the format, shared by `uwbctl replay`
// and `uwbsim --offline` (the tags' own EKF output).
//
// Host-only. Thread-safety: none (writes to the caller's CsvWriter).
#pragma once

#include <cstdint>
#include <string_view>

#include "core/estimation/tag_tracker.h"
#include "sdk/csv/csv_writer.h"

namespace uwb {

// Per-epoch quality columns of a row.
struct PositionRowQuality {
  uint32_t fused = 0;
  uint32_t rejected = 0;
  uint32_t nlos = 0;
  double mean_test_ratio = 0;
};

// Writes the header row (kPositionsHeader of replay.h).
void WritePositionsHeader(CsvWriter& out);
// Writes one row: t_ns, tag, state and quality.
void WritePositionRow(CsvWriter& out, int64_t t_ns, std::string_view tag, const TrackState& state,
                      const PositionRowQuality& quality);

}  // namespace uwb
