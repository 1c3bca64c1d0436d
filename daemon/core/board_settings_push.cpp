#include "daemon/core/board_settings_push.h"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace uwb {

void BoardSettingsPush::Sync(const DeviceRecord& record, int64_t now_ns) {
  const uint64_t id = record.device_id;
  if (record.role != DeviceRole::kTag || record.state != DeviceState::kApproved || record.settings_sequence == 0 ||
      record.settings_sequence == record.settings_acked_sequence) {
    pending_.erase(id);
    return;
  }
  Pending& p = pending_.try_emplace(id, Pending{{}, RetryBackoff(backoff_, id)}).first->second;
  p.settings.set_sequence(record.settings_sequence);
  p.settings.set_antenna_delay_ticks(record.antenna_delay_ticks.value_or(0));
  errors_.erase(id);
  SendNow(id, p, now_ns, true);
}

void BoardSettingsPush::SendNow(uint64_t id, Pending& p, int64_t now_ns, bool first) {
  if (first) {
    p.backoff.Start(now_ns);
  } else {
    p.backoff.Retried(now_ns);
  }
  if (send_(id, p.settings)) ++counters_.sent;
}

void BoardSettingsPush::OnAck(GatewayDevice& dev, const v1::BoardSettingsAck& ack, int64_t) {
  const uint64_t id = dev.record.device_id;
  const auto it = pending_.find(id);
  if (it == pending_.end() || ack.sequence() != it->second.settings.sequence()) return;  // late or stray
  pending_.erase(it);
  if (ack.result() == v1::CONFIG_RESULT_APPLIED) {
    ++counters_.applied;
    dev.record.settings_acked_sequence = ack.sequence();
    const uint32_t seq = ack.sequence();
    OnStore(store_, [id, seq](Store& s) {
      if (auto r = s.SetSettingsAcked(id, seq); !r.ok()) spdlog::warn("settings ack of {:016x}: {}", id, r.status().ToString());
    });
    return;
  }
  ++counters_.refused;
  errors_[id] = std::string(v1::ConfigResult_Name(ack.result())) + ": " + ack.error_detail();
  spdlog::warn("board {:016x} refused BoardSettings {}: {}", id, ack.sequence(), errors_[id]);
}

void BoardSettingsPush::Tick(int64_t now_ns) {
  for (auto& [id, p] : pending_) {
    if (p.backoff.due(now_ns)) SendNow(id, p, now_ns, false);
  }
}

int64_t BoardSettingsPush::next_due_ns() const {
  int64_t next = INT64_MAX;
  for (const auto& [id, p] : pending_) next = std::min(next, p.backoff.next_ns());
  return next;
}

std::string BoardSettingsPush::last_error(uint64_t device_id) const {
  const auto it = errors_.find(device_id);
  return it == errors_.end() ? std::string() : it->second;
}

}  // namespace uwb
