// BoardSettingsPush: delivers each tag's own settings (BoardSettings, issue 13; docs/protocol.md
// "Board settings") and tracks its BoardSettingsAck. A tag whose stored settings_sequence differs
// from the one it acked last gets a BoardSettings{sequence, antenna_delay_ticks} when its session
// starts (Sync) and after an operator change (Sync again), retransmitted on the ConfigPush backoff
// (500 ms doubling to 30 s) until acked. APPLIED of the current sequence is recorded in the device's
// record and the store (settings_acked_sequence); STALE / INVALID / UNSUPPORTED stop the
// retransmission and are kept as last_error (the operator sees it; a new value or session retries).
// Anchors are never sent one (their delay is their anchor table entry).
// Thread-safety: none (the core thread).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "daemon/configpush/retry_backoff.h"
#include "daemon/core/device_registry.h"
#include "daemon/core/store_executor.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

class BoardSettingsPush {
 public:
  // Sends one BoardSettings to the device; false when it cannot now (no session).
  using Send = std::function<bool(uint64_t device_id, const v1::BoardSettings& settings)>;

  BoardSettingsPush(BackoffOptions backoff, Send send, StoreExecutor& store)
      : backoff_(backoff), send_(std::move(send)), store_(store) {}

  // The device's session started or its stored settings changed (`record` is current).
  void Sync(const DeviceRecord& record, int64_t now_ns);
  void OnAck(GatewayDevice& dev, const v1::BoardSettingsAck& ack, int64_t now_ns);
  void Tick(int64_t now_ns);
  int64_t next_due_ns() const;
  void Forget(uint64_t device_id) { pending_.erase(device_id); }

  bool pending(uint64_t device_id) const { return pending_.count(device_id) != 0; }
  // The device's last refusal ("INVALID: antenna_delay_ticks: above 65535"), "" for none.
  std::string last_error(uint64_t device_id) const;

  struct Counters {
    uint64_t sent = 0;     // retransmissions too
    uint64_t applied = 0;
    uint64_t refused = 0;
  };
  const Counters& counters() const { return counters_; }

 private:
  struct Pending {
    v1::BoardSettings settings;
    RetryBackoff backoff;
  };
  void SendNow(uint64_t id, Pending& p, int64_t now_ns, bool first);

  BackoffOptions backoff_;
  Send send_;
  StoreExecutor& store_;
  std::map<uint64_t, Pending> pending_;
  std::map<uint64_t, std::string> errors_;
  Counters counters_;
};

}  // namespace uwb
