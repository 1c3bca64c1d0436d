#include "daemon/core/tag_calibration.h"

#include <cmath>

#include "core/ranging/range_bias.h"

namespace uwb {

const char* TagCalibrationStateName(TagCalibrationState s) {
  switch (s) {
    case TagCalibrationState::kCollecting: return "collecting";
    case TagCalibrationState::kDone: return "done";
    case TagCalibrationState::kFailed: return "failed";
  }
  return "unknown";
}

TagCalibration::TagCalibration(uint32_t id, TagCalibrationRequest request, uint16_t current_register_ticks,
                               std::vector<TagCalibrationAnchor> anchors, int64_t start_ns)
    : id_(id),
      request_(std::move(request)),
      current_(current_register_ticks),
      anchors_(std::move(anchors)),
      start_ns_(start_ns),
      end_ns_(start_ns + int64_t(request_.duration_s * 1e9)) {
  for (size_t i = 0; i < anchors_.size(); ++i) by_short_[anchors_[i].short_address] = i;
}

void TagCalibration::OnRangeReport(const v1::RangeReport& report, int64_t now_ns) {
  if (state_ != TagCalibrationState::kCollecting || now_ns > end_ns_) return;
  for (const v1::RangeMeasurement& m : report.measurements()) {
    const auto it = by_short_.find(uint16_t(m.anchor_id()));
    if (m.status() != v1::RANGE_STATUS_OK || it == by_short_.end() || !std::isfinite(m.range_m())) {
      ++ignored_;
      continue;
    }
    // The tag reports range_m - PowerRangeBiasM(rx_dbm) (firmware/app/tag_app.cpp): undo it, the
    // solver applies the same model to the raw range.
    const double rx = double(m.rx_dbm());
    calibration::TagRange r;
    r.anchor = anchors_[it->second].device_id;
    r.range_m = double(m.range_m()) + PowerRangeBiasM(rx);
    r.rx_dbm = rx;
    ranges_.push_back(r);
    ++heard_[r.anchor];
  }
}

void TagCalibration::Restore(Stored stored) {
  state_ = stored.state;
  message_ = std::move(stored.message);
  ignored_ = stored.ignored;
  result_ = std::move(stored.result);
  if (state_ != TagCalibrationState::kDone) result_.reset();
  accepted_ = stored.accepted;
  settings_sequence_ = stored.settings_sequence;
  // elapsed_s() of a finished calibration is end - start: keep the stored one.
  end_ns_ = start_ns_ + int64_t(stored.elapsed_s * 1e9);
  ranges_.clear();
  heard_.clear();
  restored_ = Stored{};
  restored_->ranges = stored.ranges;
  restored_->anchors_heard = stored.anchors_heard;
}

double TagCalibration::elapsed_s(int64_t now_ns) const {
  const int64_t t = finished() ? end_ns_ : now_ns;
  return double(std::max<int64_t>(0, std::min(t, end_ns_) - start_ns_)) * 1e-9;
}

const TagCalibrationAnchor* TagCalibration::AnchorByDevice(uint64_t device_id) const {
  for (const TagCalibrationAnchor& a : anchors_) {
    if (a.device_id == device_id) return &a;
  }
  return nullptr;
}

void TagCalibration::Solve() {
  std::vector<calibration::TagAnchor> anchors;
  for (const TagCalibrationAnchor& a : anchors_) anchors.push_back({a.device_id, a.position_m});
  Result<calibration::TagDelayResult> r =
      calibration::SolveTagDelay(request_.tag, request_.point_m, current_, ranges_, anchors);
  if (!r.ok()) return Fail(r.status().message());
  result_ = std::move(r).value();
  state_ = TagCalibrationState::kDone;
  char buf[160];
  std::snprintf(buf, sizeof buf, "delay error %+.2f ticks (sigma %.2f) from %d ranges to %zu anchors: register %u -> %u",
                result_->delay_error_ticks, result_->sigma_ticks, result_->ranges, result_->anchors.size(),
                unsigned(current_), unsigned(result_->proposed_register_ticks));
  message_ = buf;
  if (result_->inconsistent) message_ += "; " + result_->note;
}

void TagCalibration::Fail(std::string why) {
  state_ = TagCalibrationState::kFailed;
  message_ = std::move(why);
}

}  // namespace uwb
