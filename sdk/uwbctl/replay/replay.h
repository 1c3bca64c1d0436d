// Replay engine of `uwbctl replay`: runs recorded range logs through the tag estimator.
//
// Reads ANCHORS.csv (anchors_csv.h) and RANGES.csv (`t_ns,tag,anchor,range_m[,rx_dbm,fp_dbm]`), runs
// one estimator per tag and writes POSITIONS.csv: one row per tag per processed timestamp ("epoch":
// the rows of a tag that share t_ns) once the tag has a fix. Formats: docs/formats.md.
// Estimators (ReplayEstimator): kWindow (the default), the gateway's sliding-window robust estimator
// (daemon/estimation/window/window_estimator.h; each epoch is one batch, the row is the head of the
// window: causal, no lag), or kEkf, the tag firmware's TagTracker, range by range.
// smooth (kWindow only): the offline smoother. Every epoch's row is taken from the window state of
// its node when that node leaves the window (or at the end of the log), i.e. after window_s of
// LATER ranges were fused as well (fixed-lag smoothing with lag = window_s), extrapolated from the
// node time to the epoch time; the covariance written is the causal one (conservative). Rows are
// then written in time order over all tags.
//
// Bad rows (field count, unparsable value, bad tag id, unknown anchor, absurd range or power, time
// going backwards for a tag) stop the run with "FILE:LINE: reason" unless skip_bad is set; then they
// are skipped and counted per BadRow kind. Ranges that are merely implausible for the filter
// (outside FilterSettings::min_range_m/max_range_m) are not bad rows: the tracker rejects and counts
// them like any other measurement.
//
// Host-only; the estimator itself never allocates, the engine allocates per new tag only.
// Thread-safety: RunReplay is reentrant (no shared state); the progress callback runs on the
// calling thread.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "core/estimation/tag_tracker.h"
#include "core/geometry/site_bounds.h"
#include "daemon/estimation/window/window_estimator.h"
#include "sdk/csv/csv_reader.h"
#include "sdk/uwbctl/replay/filter_toml.h"
#include "sdk/uwbctl/replay/positions_csv.h"  // kPositionsHeader

namespace uwb {

// Range rows outside [kReplayMinRangeM, kReplayMaxRangeM] are bad rows, not measurements: TWR noise
// near zero explains a few decimetres below 0, nothing explains more, and no UWB link reaches 1 km.
inline constexpr double kReplayMinRangeM = -0.5;
inline constexpr double kReplayMaxRangeM = 1000.0;
// rx_dbm / fp_dbm outside this interval are bad rows (DW3000 reports roughly -120 .. -10 dBm).
inline constexpr double kReplayMinPowerDbm = -200.0;
inline constexpr double kReplayMaxPowerDbm = 30.0;
inline constexpr size_t kMaxTagIdLength = 32;

// RANGES.csv: its schema for CsvReader and the column indices (also read by bench/accuracy_bench).
namespace ranges_csv {
inline constexpr std::array<CsvColumn, 6> kRangesSchema = {{{"t_ns", true},
                                                     {"tag", true},
                                                     {"anchor", true},
                                                     {"range_m", true},
                                                     {"rx_dbm", false},
                                                     {"fp_dbm", false}}};
enum RangeColumn : size_t { kT, kTag, kAnchor, kRange, kRx, kFp };
}  // namespace ranges_csv

enum class BadRow : uint8_t {
  kFieldCount = 0,  // wrong number of fields
  kMalformed,       // broken quoting
  kNotANumber,      // t_ns, range_m, rx_dbm or fp_dbm does not parse (or is empty when required)
  kBadTag,          // empty tag id or longer than kMaxTagIdLength
  kUnknownAnchor,   // anchor id not in ANCHORS.csv
  kBadRange,        // range_m outside [kReplayMinRangeM, kReplayMaxRangeM]
  kBadPower,        // rx_dbm or fp_dbm outside [kReplayMinPowerDbm, kReplayMaxPowerDbm]
  kTimeBackwards,   // t_ns smaller than the previous row of the same tag
};
inline constexpr size_t kBadRowKinds = 8;
static_assert(kBadRowKinds == static_cast<size_t>(BadRow::kTimeBackwards) + 1,
              "kBadRowKinds counts the BadRow values (kTimeBackwards is the last)");
// Short name used on stderr and in tests, e.g. "unknown_anchor". Never null.
const char* BadRowName(BadRow kind);

struct ReplayProgress {
  uint64_t rows = 0;         // range rows read so far
  size_t bytes_done = 0;     // of RANGES.csv
  size_t bytes_total = 0;
  double elapsed_s = 0;
};

enum class ReplayEstimator : uint8_t {
  kWindow = 0,  // sliding-window robust estimator (the gateway's)
  kEkf,         // the tag's EKF (TagTracker)
};
// "window" / "ekf". Never null.
const char* ReplayEstimatorName(ReplayEstimator e);

struct ReplayOptions {
  std::string anchors_path;
  std::string ranges_path;
  std::string out_path;
  ReplayFilterConfig filter;            // normally defaults, or LoadFilterToml()
  std::optional<double> fixed_height_m;  // set: fixed-height mode at this height (overrides filter)
  SiteBounds bounds;                     // site bounds for every tag (default: none); must Validate()
  bool skip_bad = false;
  ReplayEstimator estimator = ReplayEstimator::kWindow;
  bool smooth = false;  // offline smoother (kWindow only; kInputError with kEkf)
  // Called about every progress_interval_s seconds (checked every 64Ki rows); may be empty.
  std::function<void(const ReplayProgress&)> progress;
  double progress_interval_s = 1.0;
};

struct ReplayStats {
  uint64_t rows = 0;         // data rows read from RANGES.csv (including bad ones)
  uint64_t rows_used = 0;    // rows given to a tracker
  uint64_t tags = 0;
  uint64_t epochs = 0;       // (tag, timestamp) groups processed
  uint64_t fixes = 0;        // POSITIONS.csv rows written
  std::array<uint64_t, kBadRowKinds> bad_rows{};
  std::array<std::string, kBadRowKinds> first_bad_row;  // first "FILE:LINE: reason" of each kind
  uint64_t bad_rows_total = 0;
  TrackerCounters measurements;  // summed over all tags
  double seconds = 0;            // wall time of the whole run
};

enum class ReplayOutcome : uint8_t {
  kOk = 0,
  kInputError,   // missing/invalid file, bad header, bad row without skip_bad, bad settings
  kOutputError,  // POSITIONS.csv cannot be written
};

struct ReplayResult {
  ReplayOutcome outcome = ReplayOutcome::kOk;
  std::string error;  // "FILE:LINE: reason" or "FILE: reason" when outcome != kOk
  ReplayStats stats;
};

ReplayResult RunReplay(const ReplayOptions& options);

}  // namespace uwb
