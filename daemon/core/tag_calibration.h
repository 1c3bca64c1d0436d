// TagCalibration: one tag's antenna-delay calibration at a surveyed point (issue 13; docs/calibration.md
// "Tag calibration"). The operator says "tag T is at point P": for `duration_s` of gateway time the
// core hands the tag's RangeReports here; each OK measurement to an anchor of the snapshot (the
// survey's anchors with an approved board, by short address) is kept as a raw range (the report's
// range_m plus the power bias the tag subtracted: core/ranging/range_bias.h) with its rx level. Then
// Solve() runs calibration::SolveTagDelay (the anchor solver's model, the anchors' delays known) and
// the calibration is kDone with the proposal (delay, standard error, per-anchor residuals, the
// "tag moved or wrong point" flag) or kFailed naming why (too few anchors or ranges). Nothing changes
// on the tag until Accept (GatewayCore::AcceptTagCalibration): the store's device delay (history:
// who, when, before, after) and a BoardSettings the tag acks.
// Kept across restarts (store table tag_calibrations, tag_calibration_record.h): Restore() gives a
// calibration read back its stored state, counts and result (no ranges: they are not stored).
// No I/O; times are the gateway's monotonic ns. Thread-safety: none (the core thread).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "daemon/calibration/tag_delay_solver.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

enum class TagCalibrationState : uint8_t { kCollecting, kDone, kFailed };
const char* TagCalibrationStateName(TagCalibrationState s);  // "collecting", "done", "failed"

struct TagCalibrationRequest {
  uint64_t tag = 0;
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();  // surveyed point, site frame
  double duration_s = 10;                              // collection time, (0, 300]
  std::string who = "api";
};

struct TagCalibrationAnchor {
  std::string anchor_id;
  uint64_t device_id = 0;
  uint16_t short_address = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
};

class TagCalibration {
 public:
  TagCalibration(uint32_t id, TagCalibrationRequest request, uint16_t current_register_ticks,
                 std::vector<TagCalibrationAnchor> anchors, int64_t start_ns);

  uint32_t id() const { return id_; }
  const TagCalibrationRequest& request() const { return request_; }
  TagCalibrationState state() const { return state_; }
  bool finished() const { return state_ != TagCalibrationState::kCollecting; }
  const std::vector<TagCalibrationAnchor>& anchors() const { return anchors_; }
  uint16_t current_register_ticks() const { return current_; }

  // Wall-clock times (ms since the Unix epoch) the core sets: when it started and finished.
  int64_t started_at_ms() const { return started_at_ms_; }
  int64_t finished_at_ms() const { return finished_at_ms_; }
  void set_started_at_ms(int64_t ms) { started_at_ms_ = ms; }
  void set_finished_at_ms(int64_t ms) { finished_at_ms_ = ms; }

  // A calibration read back from the store: its state, message, progress counts, result and
  // acceptance as stored; no further range is taken.
  struct Stored {
    TagCalibrationState state = TagCalibrationState::kFailed;
    std::string message;
    size_t ranges = 0, anchors_heard = 0;
    uint64_t ignored = 0;
    double elapsed_s = 0;
    std::optional<calibration::TagDelayResult> result;
    bool accepted = false;
    uint32_t settings_sequence = 0;
  };
  void Restore(Stored stored);

  void OnRangeReport(const v1::RangeReport& report, int64_t now_ns);
  bool Due(int64_t now_ns) const { return state_ == TagCalibrationState::kCollecting && now_ns >= end_ns_; }
  int64_t end_ns() const { return end_ns_; }
  void Solve();
  void Fail(std::string why);

  // Progress.
  size_t ranges() const { return restored_ ? restored_->ranges : ranges_.size(); }
  size_t anchors_heard() const { return restored_ ? restored_->anchors_heard : heard_.size(); }
  uint64_t ignored_measurements() const { return ignored_; }  // not OK, or to an unknown anchor
  double elapsed_s(int64_t now_ns) const;
  const std::string& message() const { return message_; }

  // kDone only.
  const calibration::TagDelayResult* result() const { return result_ ? &*result_ : nullptr; }
  const TagCalibrationAnchor* AnchorByDevice(uint64_t device_id) const;

  // Acceptance (GatewayCore).
  bool accepted() const { return accepted_; }
  uint32_t settings_sequence() const { return settings_sequence_; }
  void MarkAccepted(uint32_t sequence) {
    accepted_ = true;
    settings_sequence_ = sequence;
  }

 private:
  uint32_t id_;
  TagCalibrationRequest request_;
  uint16_t current_;
  std::vector<TagCalibrationAnchor> anchors_;
  std::map<uint16_t, size_t> by_short_;
  int64_t start_ns_, end_ns_;
  TagCalibrationState state_ = TagCalibrationState::kCollecting;
  std::vector<calibration::TagRange> ranges_;
  std::map<uint64_t, int> heard_;
  uint64_t ignored_ = 0;
  std::string message_;
  std::optional<calibration::TagDelayResult> result_;
  bool accepted_ = false;
  uint32_t settings_sequence_ = 0;
  int64_t started_at_ms_ = 0, finished_at_ms_ = 0;
  std::optional<Stored> restored_;  // counts of a calibration read back (result etc. moved out)
};

}  // namespace uwb
