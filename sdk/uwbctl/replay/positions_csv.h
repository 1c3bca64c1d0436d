// POSITIONS.csv rows (docs/formats.md): the one writer of the format, shared by `uwbctl replay`
// and `uwbsim --offline` (the tags' own EKF output).
//
// Host-only. Thread-safety: none (writes to the caller's CsvWriter).
#pragma once

#include <cstdint>
#include <string_view>

#include "core/estimation/epoch_quality.h"
#include "core/estimation/tag_tracker.h"
#include "sdk/csv/csv_writer.h"

namespace uwb {

// The POSITIONS.csv header (no trailing newline).
extern const char kPositionsHeader[];

// Writes the header row (kPositionsHeader).
void WritePositionsHeader(CsvWriter& out);
// Writes one row: t_ns, tag, state and the epoch's quality (anchors_fused, anchors_rejected, nlos,
// mean_test_ratio: see core/estimation/epoch_quality.h).
void WritePositionRow(CsvWriter& out, int64_t t_ns, std::string_view tag, const TrackState& state,
                      const EpochQuality& quality);

}  // namespace uwb
