// Gateway: metrics (see gateway.h).
#include "daemon/hub/position_hub.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {

void Gateway::RegisterMetrics() {
  MetricsRegistry& m = *metrics_;
  packets_ = &m.AddCounter("uwbd_datagrams_received_total", "Device-protocol datagrams received.");
  bytes_ = &m.AddCounter("uwbd_datagram_bytes_received_total", "Bytes of device-protocol datagrams received.");
  auto& drops = m.AddCounterFamily("uwbd_datagrams_dropped_total", "Datagrams dropped, by reason.", {"reason"});
  for (size_t i = 0; i < size_t(DropReason::kCount); ++i) {
    drops_[i] = &drops.WithLabels({DropReasonName(static_cast<DropReason>(i))});
  }
  udp_.set_kernel_drop_counter(&m.AddCounter(
      "uwbd_udp_kernel_drops_total",
      "Device-protocol datagrams the kernel dropped before uwbd read them (receive buffer full; SO_RXQ_OVFL)."));
  ranges_metric_ = &m.AddCounter("uwbd_range_measurements_total", "Range measurements fed to the server EKF.");
  position_reports_ = &m.AddCounter("uwbd_position_reports_total", "PositionReports received from tags.");
  pushes_sent_ = &m.AddCounter("uwbd_config_pushes_sent_total", "ConfigPush datagrams sent (retransmissions too).");
  acks_ = &m.AddCounter("uwbd_config_acks_total", "ConfigAcks received.");
  refused_ = &m.AddCounter("uwbd_config_refused_total", "ConfigAcks refusing a revision (invalid, unsupported, stale).");
  cross_events_ = &m.AddCounter("uwbd_crosscheck_events_total", "Cross-check state changes of tags.");
  commands_sent_ = &m.AddCounter("uwbd_commands_sent_total", "Command downlinks sent to boards (identify, reboot).");
  challenges_sent_ = &m.AddCounter("uwbd_handshake_challenges_total", "Challenges sent in answer to a Hello.");
  hello_requests_sent_ = &m.AddCounter("uwbd_handshake_hello_requests_total",
                                       "Empty Challenges sent for sealed frames no session opens (say Hello).");
  sessions_established_ = &m.AddCounter("uwbd_sessions_established_total",
                                        "Sessions established by a proven handshake (new or replacing one).");
  answers_suppressed_ = &m.AddCounter("uwbd_unauthenticated_answers_suppressed_total",
                                      "Answers to unauthenticated frames not sent: larger than the frame.");
  auto_approvals_ = &m.AddCounter("uwbd_auto_approvals_total", "Boards approved by enroll=auto.");
  auto_approvals_capped_ = &m.AddCounter("uwbd_auto_approvals_capped_total",
                                         "Boards left pending by enroll=auto's per-minute or total cap.");
  auto& cmd_acks = m.AddCounterFamily("uwbd_command_acks_total", "CommandAcks received, by result.", {"result"});
  command_acks_ = {&cmd_acks.WithLabels({"unspecified"}), &cmd_acks.WithLabels({"done"}),
                   &cmd_acks.WithLabels({"rejected"}), &cmd_acks.WithLabels({"unsupported"})};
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

void Gateway::RefreshMetrics() {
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
}

}  // namespace uwb
