// Gateway: metrics and the JSON snapshots of the admin routes (see gateway.h).
#include <nlohmann/json.hpp>

#include "daemon/hub/position_hub.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

std::string Hex(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%016llx", static_cast<unsigned long long>(v));
  return b;
}

nlohmann::json Vec(const Vector3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

}  // namespace

void Gateway::RegisterMetrics() {
  MetricsRegistry& m = *metrics_;
  packets_ = &m.AddCounter("uwbd_datagrams_received_total", "Device-protocol datagrams received.");
  bytes_ = &m.AddCounter("uwbd_datagram_bytes_received_total", "Bytes of device-protocol datagrams received.");
  auto& drops = m.AddCounterFamily("uwbd_datagrams_dropped_total", "Datagrams dropped, by reason.", {"reason"});
  for (size_t i = 0; i < size_t(DropReason::kCount); ++i) {
    drops_[i] = &drops.WithLabels({DropReasonName(static_cast<DropReason>(i))});
  }
  ranges_metric_ = &m.AddCounter("uwbd_range_measurements_total", "Range measurements fed to the server EKF.");
  position_reports_ = &m.AddCounter("uwbd_position_reports_total", "PositionReports received from tags.");
  pushes_sent_ = &m.AddCounter("uwbd_config_pushes_sent_total", "ConfigPush datagrams sent (retransmissions too).");
  acks_ = &m.AddCounter("uwbd_config_acks_total", "ConfigAcks received.");
  refused_ = &m.AddCounter("uwbd_config_refused_total", "ConfigAcks refusing a revision (invalid, unsupported, stale).");
  cross_events_ = &m.AddCounter("uwbd_crosscheck_events_total", "Cross-check state changes of tags.");
  estimator_latency_ = &m.AddHistogram(
      "uwbd_estimator_latency_seconds", "Server EKF time per RangeReport.",
      {1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 5e-3});
  lagging_ = &m.AddGauge("uwbd_config_lagging_devices", "Approved devices that have not acked the latest revision.");
  refused_devices_ = &m.AddGauge("uwbd_config_refused_devices", "Approved devices that refused the latest revision.");
  revision_metric_ = &m.AddGauge("uwbd_config_revision", "Latest config revision.");
  auto& by_state = m.AddGaugeFamily("uwbd_devices", "Devices by enrollment state.", {"state"});
  devices_by_state_[0] = &by_state.WithLabels({"pending"});
  devices_by_state_[1] = &by_state.WithLabels({"approved"});
  devices_by_state_[2] = &by_state.WithLabels({"rejected"});
  m.AddGaugeCallback("uwbd_tracked_tags", "Tags with a server-side tracker.",
                     [this] { return tracked_tags_.load(std::memory_order_relaxed); });
}

void Gateway::RefreshSnapshots() {
  tracked_tags_.store(double(estimator_.tag_count()), std::memory_order_relaxed);
  std::array<int, 3> states{};
  int lagging = 0, refused = 0;
  for (const auto& [id, d] : devices_) {
    ++states[size_t(d.record.state)];
    if (d.record.state != DeviceState::kApproved || revision_ == 0) continue;
    if (d.refused_revision == revision_) ++refused;
    else if (d.record.acked_revision.value_or(0) < revision_) ++lagging;
  }
  for (size_t i = 0; i < 3; ++i) devices_by_state_[i]->Set(states[i]);
  lagging_->Set(lagging);
  refused_devices_->Set(refused);
  revision_metric_->Set(double(revision_));

  std::string devices, anchors;
  if (devices_dirty_) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& [id, d] : devices_) {
      const DeviceRecord& r = d.record;
      nlohmann::json j{{"id", Hex(id)},
                       {"state", DeviceStateName(r.state)},
                       {"fingerprint", FingerprintOf(r.public_key).data()},
                       {"firmware_version", r.firmware_version}};
      j["role"] = r.role ? nlohmann::json(DeviceRoleName(*r.role)) : nlohmann::json(nullptr);
      j["short_address"] = r.short_address ? nlohmann::json(*r.short_address) : nlohmann::json(nullptr);
      j["acked_revision"] = r.acked_revision.value_or(0);
      j["refused_revision"] = d.refused_revision;
      if (r.last_config_error) j["config_error"] = *r.last_config_error;
      j["last_seen_ms"] = r.last_seen_ms.value_or(0);
      j["online"] = d.endpoint.valid();
      list.push_back(std::move(j));
    }
    devices = nlohmann::json{{"revision", revision_}, {"devices", std::move(list)}}.dump();
    devices_dirty_ = false;
  }
  if (anchors_dirty_) {
    nlohmann::json list = nlohmann::json::array();
    for (const AnchorRecord& a : anchors_) {
      nlohmann::json j{{"id", a.fields.id},         {"x", a.fields.x_m},
                       {"y", a.fields.y_m},         {"z", a.fields.z_m},
                       {"antenna_delay", a.fields.antenna_delay_ticks}, {"version", a.version}};
      j["device"] = a.fields.device_id ? nlohmann::json(Hex(*a.fields.device_id)) : nlohmann::json(nullptr);
      list.push_back(std::move(j));
    }
    anchors = nlohmann::json{{"revision", revision_}, {"anchors", std::move(list)}}.dump();
    anchors_dirty_ = false;
  }
  nlohmann::json pos = nlohmann::json::array();
  for (const auto& [id, l] : latest_) {
    nlohmann::json j{{"tag", Hex(id)}, {"t_ns", l.t_ns}, {"cross_check", CrossCheckStateName(l.cross)},
                     {"discrepancy_m", l.discrepancy_m}, {"discrepancy_normalised", l.normalised}};
    j["server"] = l.server_valid ? Vec(l.server) : nlohmann::json(nullptr);
    j["tag_estimate"] = l.tag_valid ? Vec(l.tag) : nlohmann::json(nullptr);
    pos.push_back(std::move(j));
  }
  std::string positions = nlohmann::json{{"positions", std::move(pos)}}.dump();
  std::lock_guard<std::mutex> lock(snapshot_mu_);
  if (!devices.empty()) devices_json_ = std::move(devices);
  if (!anchors.empty()) anchors_json_ = std::move(anchors);
  positions_json_ = std::move(positions);
}

std::string Gateway::DevicesJson() const {
  std::lock_guard<std::mutex> lock(snapshot_mu_);
  return devices_json_;
}
std::string Gateway::AnchorsJson() const {
  std::lock_guard<std::mutex> lock(snapshot_mu_);
  return anchors_json_;
}
std::string Gateway::PositionsJson() const {
  std::lock_guard<std::mutex> lock(snapshot_mu_);
  return positions_json_;
}

}  // namespace uwb
