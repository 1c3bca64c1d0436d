#include "daemon/estimation/server_estimator.h"

#include <cmath>

namespace uwb {

ServerEstimator::ServerEstimator(FilterSettings settings, CrossCheckOptions cross)
    : settings_(settings), cross_options_(cross) {
  if (!settings_.Validate().ok()) settings_ = FilterSettings{};
  obs_.reserve(kMaxAnchors * 2);
  statuses_.reserve(kMaxAnchors * 2);
}

size_t ServerEstimator::tag_state_bytes() { return sizeof(TagState); }

size_t ServerEstimator::SetAnchors(std::span<const EstimatorAnchor> anchors) {
  table_.Clear();
  anchors_.clear();
  for (const EstimatorAnchor& a : anchors) {
    if (!table_.Add(a.short_address, a.position_m, a.range_bias_m).ok()) {
      ++ignored_anchors_;
      continue;
    }
    anchors_.push_back(a);
  }
  for (auto& [tag, s] : tags_) s->tracker.Reset();
  return anchors_.size();
}

bool ServerEstimator::SetFilterSettings(const FilterSettings& settings) {
  if (!settings.Validate().ok()) return false;
  settings_ = settings;
  // Ignored: Configure fails only for settings that fail Validate(), checked above.
  for (auto& [tag, s] : tags_) s->tracker.Configure(settings_).IgnoreError();
  return true;
}

Status ServerEstimator::SetBounds(const SiteBounds& bounds) {
  if (const Status st = bounds.Validate(); !st.ok()) return st;
  bounds_ = bounds;
  // Ignored: SetBounds fails only for bounds that fail Validate(), checked above.
  for (auto& [tag, s] : tags_) s->tracker.SetBounds(bounds_).IgnoreError();
  return Status();
}

ServerEstimator::TagState& ServerEstimator::Get(uint64_t tag) {
  auto it = tags_.find(tag);
  if (it == tags_.end()) {
    it = tags_.emplace(tag, std::make_unique<TagState>(&table_, settings_, cross_options_)).first;
    // Ignored: bounds_ passed Validate() in SetBounds (or is the default, empty).
    it->second->tracker.SetBounds(bounds_).IgnoreError();
  }
  return *it->second;
}

void ServerEstimator::Fill(uint64_t tag, const TagState& s, int64_t rx_ns, PositionUpdate* u) const {
  u->tag_device_id = tag;
  u->t_ns = rx_ns;
  u->measurement_count = 0;
  u->measurements_dropped = 0;
  u->server.valid = s.tracker.has_fix();
  if (u->server.valid) {
    const TrackState st = s.tracker.state();
    u->server.position_m = st.position;
    u->server.covariance_m2 = st.position_covariance;
  }
  u->tag.valid = s.have_report;
  if (s.have_report) {
    u->tag.position_m = s.last_report.position_m;
    u->tag.covariance_m2 = s.last_report.covariance_m2;
  }
  u->cross_check = s.cross.state();
  u->diverged_since_ns = s.cross.diverged_since_ns();
  if (s.last_discrepancy.valid && s.cross.state() != CrossCheckState::kNoData) {
    u->discrepancy_m = s.last_discrepancy.metres;
    u->discrepancy_normalised = s.last_discrepancy.normalised;
  } else {
    u->discrepancy_m = 0;
    u->discrepancy_normalised = 0;
  }
}

void ServerEstimator::OnRanges(uint64_t tag, int64_t board_t_ns, int64_t rx_ns,
                               std::span<const ServerRange> ranges, PositionUpdate* update) {
  TagState& s = Get(tag);
  obs_.clear();
  for (const ServerRange& r : ranges) {
    const uint16_t index = table_.Find(r.anchor_short_address);
    if (index == kNoAnchor) {
      ++unknown_anchor_ranges_;
      continue;
    }
    RangeObservation o;
    o.t_ns = board_t_ns;
    o.anchor_index = index;
    o.range_m = r.range_m;
    o.rx_minus_fp_db = r.rx_minus_fp_db;
    obs_.push_back(o);
  }
  statuses_.resize(obs_.size());
  if (!obs_.empty()) s.tracker.UpdateBatch(obs_.data(), obs_.size(), statuses_.data());
  Fill(tag, s, rx_ns, update);
  for (size_t i = 0; i < obs_.size(); ++i) {
    AnchorMeasurementStatus m;
    m.anchor_device_id = anchors_[statuses_[i].anchor_index].device_id;
    m.status = statuses_[i];
    update->AddMeasurement(m);
  }
}

bool ServerEstimator::OnTagReport(uint64_t tag, const TagReport& report, int64_t rx_ns,
                                  PositionUpdate* update) {
  TagState& s = Get(tag);
  s.have_report = true;
  s.last_report = report;
  bool changed = false;
  if (s.tracker.has_fix()) {
    const TrackState predicted = s.tracker.PredictTo(report.board_t_ns);
    s.last_discrepancy = ComputeDiscrepancy(predicted.position, predicted.position_covariance,
                                            report.position_m, report.covariance_m2);
    if (s.last_discrepancy.valid) changed = s.cross.OnComparison(s.last_discrepancy.normalised, rx_ns);
  }
  Fill(tag, s, rx_ns, update);
  return changed;
}

}  // namespace uwb
