#include "daemon/core/tag_tracking.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {

TagTracking::TagTracking(MetricsRegistry& m, PositionHub& hub, HistoryBatcher& history)
    : hub_(hub), history_(history) {
  ranges_.reserve(64);
  ranges_metric_ = &m.AddCounter("uwbd_range_measurements_total", "Range measurements fed to the server estimator.");
  position_reports_ = &m.AddCounter("uwbd_position_reports_total", "PositionReports received from tags.");
  cross_events_ = &m.AddCounter("uwbd_crosscheck_events_total", "Cross-check state changes of tags.");
  latency_ = &m.AddHistogram("uwbd_estimator_latency_seconds", "Server estimator time per RangeReport.",
                             {1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 5e-3});
  m.AddGaugeCallback("uwbd_tracked_tags", "Tags with a server-side tracker.", [this] {
    return double(tracked_.load(std::memory_order_relaxed));
  });
}

void TagTracking::OnRangeReport(uint64_t tag, const v1::RangeReport& r, int64_t rx_ns) {
  const auto t0 = std::chrono::steady_clock::now();
  ranges_.clear();
  for (const v1::RangeMeasurement& m : r.measurements()) {
    if (m.status() != v1::RANGE_STATUS_OK && m.status() != v1::RANGE_STATUS_NLOS_SUSPECTED) continue;
    if (m.anchor_id() == 0 || m.anchor_id() >= 0xFFFF) continue;
    ServerRange s;
    s.anchor_short_address = static_cast<uint16_t>(m.anchor_id());
    s.range_m = m.range_m();
    s.rx_minus_fp_db = (m.rx_dbm() != 0 || m.fp_dbm() != 0) ? Scalar(m.rx_dbm() - m.fp_dbm()) : Scalar(0) / Scalar(0);
    ranges_.push_back(s);
  }
  ranges_metric_->Increment(ranges_.size());
  estimator_.OnRanges(tag, static_cast<int64_t>(r.board_timestamp_ns()), rx_ns, ranges_, &update_);
  latency_->Observe(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  if (update_.server.valid) rates_.CountEstimate(tag);
  Publish(update_);
  if (update_.server.valid) {
    history_.Append(tag, update_.t_ns, PositionSource::kServer, update_.server.position_m,
                    update_.server.covariance_m2);
  }
}

void TagTracking::OnPositionReport(uint64_t tag, const v1::PositionReport& r, int64_t rx_ns) {
  position_reports_->Increment();
  TagReport t;
  t.board_t_ns = static_cast<int64_t>(r.timestamp_ns());
  t.position_m = Vector3(r.x_m(), r.y_m(), r.z_m());
  Matrix3& c = t.covariance_m2;
  c << r.cov_xx(), r.cov_xy(), r.cov_xz(), r.cov_xy(), r.cov_yy(), r.cov_yz(), r.cov_xz(), r.cov_yz(), r.cov_zz();
  if (!t.position_m.allFinite() || !c.allFinite()) return;
  const bool changed = estimator_.OnTagReport(tag, t, rx_ns, &update_);
  history_.Append(tag, rx_ns, PositionSource::kTag, t.position_m, c);
  if (changed) {
    cross_events_->Increment();
    spdlog::info("tag {:#018x} cross-check now {} (discrepancy {:.2f} m, {:.1f} sigma)", tag,
                 CrossCheckStateName(update_.cross_check), update_.discrepancy_m, update_.discrepancy_normalised);
    Publish(update_);
  }
}

void TagTracking::SetAskedRate(uint64_t device_id, double hz) {
  if (!rates_.SetAsked(device_id, hz)) {
    spdlog::warn("tag {:#018x}: asked rate {} Hz refused (must be finite and >= 0); keeping {} Hz", device_id, hz,
                 rates_.asked_hz(device_id));
  }
}

void TagTracking::Publish(PositionUpdate& u) {
  u.asked_rate_hz = rates_.asked_hz(u.tag_device_id);
  u.achieved_rate_hz = rates_.achieved_hz(u.tag_device_id);
  hub_.Publish(u);
}

void TagTracking::Tick(const Now& now) {
  rates_.Tick(now.mono_ns);
  estimator_.Tick(now.wall_ns, [this](uint64_t tag, const PositionUpdate& changed) {
    cross_events_->Increment();
    spdlog::info("tag {:#018x} cross-check now {}", tag, CrossCheckStateName(changed.cross_check));
    PositionUpdate u = changed;
    Publish(u);
  });
  tracked_.store(estimator_.tag_count(), std::memory_order_relaxed);
}

}  // namespace uwb
