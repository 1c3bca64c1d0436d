// TagTracking: the gateway's own view of every tag. RangeReports feed the server estimator (one
// sliding-window estimator per tag, daemon/estimation/server_estimator.h); PositionReports (the tag's own estimate) feed its
// cross-check. Every update goes to the PositionHub (live API/WebSocket) and every valid estimate
// to the HistoryBatcher. Cross-check state changes are logged and counted.
// Rates (issue 12, daemon/core/tag_rates.h): each tag's asked rate (SetAskedRate, from the
// scheduler) and achieved rate (valid server estimates per second over the last 5 s, measured at
// Tick, from Now::mono_ns) travel with every update it publishes (PositionUpdate::asked_rate_hz /
// achieved_rate_hz), as of the last Tick (at most one slow tick, 200 ms, old).
// Time: rx_ns is the datagram's kernel receive time (wall clock); Tick takes the core's Now.
// The latency histogram (uwbd_estimator_latency_seconds) measures CPU time with steady_clock: it is
// a metric, not state. Thread-safety: none; the core thread only. Memory: buffers reused per report;
// TagRates holds one entry per tag with an asked rate or estimates in the last 5 s.
#pragma once

#include <atomic>
#include <cstdint>
#include <span>
#include <vector>

#include "daemon/core/clock.h"
#include "daemon/core/history_batcher.h"
#include "daemon/core/tag_rates.h"
#include "daemon/estimation/server_estimator.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

class Counter;
class Histogram;
class MetricsRegistry;
class PositionHub;

class TagTracking {
 public:
  TagTracking(MetricsRegistry& metrics, PositionHub& hub, HistoryBatcher& history);

  void SetAnchors(std::span<const EstimatorAnchor> anchors) { estimator_.SetAnchors(anchors); }
  void SetFilterSettings(const FilterSettings& settings) { estimator_.SetFilterSettings(settings); }
  // Site bounds for every server track; kInvalidArgument (old bounds kept) if they fail Validate().
  Status SetBounds(const SiteBounds& bounds) { return estimator_.SetBounds(bounds); }
  void OnRangeReport(uint64_t tag, const v1::RangeReport& r, int64_t rx_ns);
  void OnPositionReport(uint64_t tag, const v1::PositionReport& r, int64_t rx_ns);
  // Ages the cross-check of tags whose reports stopped; closes the achieved-rate bucket (now.mono_ns).
  void Tick(const Now& now);
  void Forget(uint64_t tag) {
    estimator_.Forget(tag);
    rates_.Forget(tag);
    tracked_.store(estimator_.tag_count(), std::memory_order_relaxed);
  }
  // The position rate the scheduler asks of the tag `device_id`, Hz (finite, >= 0; 0 = none). A
  // bad value is logged and ignored (the previous one is kept). Shown from the next update on.
  void SetAskedRate(uint64_t device_id, double hz);
  double asked_rate_hz(uint64_t device_id) const { return rates_.asked_hz(device_id); }
  // Valid server estimates per second over the last 5 s, as of the last Tick; 0 for an unknown tag.
  double achieved_rate_hz(uint64_t device_id) const { return rates_.achieved_hz(device_id); }
  size_t tag_count() const { return estimator_.tag_count(); }
  const ServerEstimator& estimator() const { return estimator_; }
  // The update of the last OnRangeReport / OnPositionReport (its server estimate feeds the scheduler).
  const PositionUpdate& last_update() const { return update_; }

 private:
  // Sets the update's rates and publishes it.
  void Publish(PositionUpdate& u);

  ServerEstimator estimator_;
  TagRates rates_;
  PositionHub& hub_;
  HistoryBatcher& history_;
  std::vector<ServerRange> ranges_;
  PositionUpdate update_;
  Counter* ranges_metric_ = nullptr;
  Counter* position_reports_ = nullptr;
  Counter* cross_events_ = nullptr;
  Histogram* latency_ = nullptr;
  std::atomic<size_t> tracked_{0};  // tag_count() as of the last Tick/Forget, for the /metrics gauge thread
};

}  // namespace uwb
