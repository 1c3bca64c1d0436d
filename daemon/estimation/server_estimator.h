// ServerEstimator: the gateway's own estimate of every tag (one WindowTracker per tag: the
// sliding-window robust estimator, daemon/estimation/window/window_estimator.h; the tag itself keeps
// its EKF) and the cross-check of each tag's PositionReport against it.
//
// Anchor mapping (docs/architecture.md, "Anchor ids"): a RangeMeasurement's anchor_id is the UWB
// short address of the anchor board (the tag learned it from ConfigPush.anchors[].id). The anchor
// table is built from the survey: each surveyed anchor whose `device` board is approved and has a
// short address becomes an entry {id = short address, position = surveyed position}. Ranges to an
// unknown short address are counted (kUnknownAnchor) and otherwise ignored.
//
// Time: trackers run on the tag's board clock (RangeReport.board_timestamp_ns); a PositionReport
// carries the same clock, so the comparison predicts the server track to the report's own time
// (WindowTracker::PredictTo, from the head of the window). Output times (PositionUpdate::t_ns) are
// the gateway's receive time.
// Settings: FilterSettings (the same struct the tags get) drive both estimators; the window's own
// tunables (WindowSettings) keep their defaults. Site bounds (SetBounds) apply to every track.
// Memory: one TagState per tag (sizeof reported by tag_state_bytes(); at most 16 KiB + the
// cross-check) in a std::unordered_map; the anchor table is shared; solver scratch is per thread.
// Survey changes rebuild the table and reset every track (each re-acquires from multilateration
// within init_window_s).
// Thread-safety: none; the gateway thread owns it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

#include "core/estimation/anchor_table.h"
#include "core/estimation/filter_settings.h"
#include "core/estimation/tag_tracker.h"
#include "core/geometry/site_bounds.h"
#include "daemon/estimation/window/window_estimator.h"
#include "daemon/estimation/cross_check.h"
#include "daemon/hub/position_update.h"

namespace uwb {

struct EstimatorAnchor {
  uint16_t short_address = 0;  // RangeMeasurement.anchor_id
  uint64_t device_id = 0;      // anchor board
  Vector3 position_m = Vector3::Zero();
  Scalar range_bias_m = 0;
};

// One range of a RangeReport, already filtered to measured ones.
struct ServerRange {
  uint16_t anchor_short_address = 0;
  Scalar range_m = 0;
  Scalar rx_minus_fp_db = Scalar(0) / Scalar(0);
};

struct TagReport {
  int64_t board_t_ns = 0;
  Vector3 position_m = Vector3::Zero();
  Matrix3 covariance_m2 = Matrix3::Zero();
};

class ServerEstimator {
 public:
  explicit ServerEstimator(FilterSettings settings = {}, CrossCheckOptions cross = {});

  // Replaces the anchor table (at most kMaxAnchors; extra ones are ignored and counted) and resets
  // every track. Returns how many anchors are in the table.
  size_t SetAnchors(std::span<const EstimatorAnchor> anchors);
  // New filter settings for every track (invalid settings are refused and the old ones kept).
  bool SetFilterSettings(const FilterSettings& settings);
  // Site bounds for every track (fixes outside are refused, estimates pulled back, the 2-D
  // two-anchor mirror resolved). An invalid SiteBounds is refused with its status; the old kept.
  Status SetBounds(const SiteBounds& bounds);
  const SiteBounds& bounds() const { return bounds_; }
  size_t anchor_count() const { return anchors_.size(); }

  // The ranges of one RangeReport of `tag` taken at board time `board_t_ns`, received at
  // `rx_ns`. Fills `update` (server estimate, last tag estimate, cross-check, measurement status).
  void OnRanges(uint64_t tag, int64_t board_t_ns, int64_t rx_ns, std::span<const ServerRange> ranges,
                PositionUpdate* update);
  // A PositionReport of `tag`, received at `rx_ns`. Compares with the server track predicted to the
  // report's time; fills `update`. Returns true if the cross-check state changed (an event).
  bool OnTagReport(uint64_t tag, const TagReport& report, int64_t rx_ns, PositionUpdate* update);
  // Moves stale cross-checks to kNoData; calls `changed(tag, update)` for each change.
  template <typename F>
  void Tick(int64_t now_ns, F&& changed);

  void Forget(uint64_t tag) { tags_.erase(tag); }
  size_t tag_count() const { return tags_.size(); }
  uint64_t unknown_anchor_ranges() const { return unknown_anchor_ranges_; }
  uint64_t ignored_anchors() const { return ignored_anchors_; }
  static size_t tag_state_bytes();

 private:
  struct TagState {
    TagState(const AnchorTable* table, const FilterSettings& s, const CrossCheckOptions& c)
        : tracker(table, s), cross(c) {}
    WindowTracker tracker;
    CrossCheck cross;
    bool have_report = false;
    TagReport last_report;
    Discrepancy last_discrepancy;
  };
  TagState& Get(uint64_t tag);
  void Fill(uint64_t tag, const TagState& s, int64_t rx_ns, PositionUpdate* u) const;

  FilterSettings settings_;
  SiteBounds bounds_;
  CrossCheckOptions cross_options_;
  AnchorTable table_;
  std::vector<EstimatorAnchor> anchors_;  // by table index
  std::unordered_map<uint64_t, std::unique_ptr<TagState>> tags_;
  std::vector<RangeObservation> obs_;
  std::vector<MeasurementStatus> statuses_;
  uint64_t unknown_anchor_ranges_ = 0;
  uint64_t ignored_anchors_ = 0;
};

template <typename F>
void ServerEstimator::Tick(int64_t now_ns, F&& changed) {
  for (auto& [tag, s] : tags_) {
    if (s->cross.OnTick(now_ns)) {
      PositionUpdate u;
      Fill(tag, *s, now_ns, &u);
      changed(tag, u);
    }
  }
}

}  // namespace uwb
