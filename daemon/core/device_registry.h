// DeviceRegistry: the boards the gateway knows and their sessions — enrollment, keys, session
// handshakes, approvals and rejections, short addresses, downlink sealing, commands.
//
// Sessions (docs/protocol.md, "Session handshake"): every session has fresh keys from a handshake
// (core/protocol/handshake.h). An unsealed Hello gets a Challenge (never larger than the Hello, sent
// to the Hello's source) and nothing else; only a sealed proof that opens under the handshake's keys
// creates or replaces a device's session, and only an authenticated frame ever sets the address
// downlink goes to. Counters restart at 1 in every session. After a restart no device has a
// session: a sealed frame that no session opens gets an empty Challenge ("say Hello"), rate-limited
// per source and never larger than that frame.
// Enrollment: a new board's proven Hello is stored as pending (durable, through the StoreExecutor);
// with enroll=auto at most auto_approve_per_minute boards a minute and auto_approve_max_total per run
// are approved (RegistryListener::AutoApprove), the rest stay pending (logged, counted).
//
// Calls: FrameIntake finds devices here; GatewayCore routes Hellos, unsessioned frames and
// authenticated uplinks here; ConfigPublisher reads devices and sends its pushes through
// SendDownlink. The registry calls only its DatagramTransport, StoreExecutor, HistoryBatcher (last
// seen) and its RegistryListener (the core).
// Time: explicit Now on events; the Clock only in store completions. Thread-safety: none; the core
// thread only. Memory: per device a DeviceRecord, an opener and a sealer; the tx buffers are reused.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <unordered_map>
#include <unordered_set>

#include "core/protocol/frame_codec.h"
#include "core/protocol/session_keys.h"
#include "daemon/app/settings.h"
#include "daemon/core/clock.h"
#include "daemon/core/datagram_transport.h"
#include "daemon/core/drop_counters.h"
#include "daemon/core/history_batcher.h"
#include "daemon/core/store_executor.h"
#include "daemon/devices/gateway_control.h"
#include "daemon/devices/handshake_table.h"
#include "daemon/ingest/rate_limiter.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

class Counter;
class Gauge;
class MetricsRegistry;

struct RegistryOptions {
  EnrollMode enroll = EnrollMode::kManual;
  size_t max_pending_devices = 1024;        // more unknown boards are dropped (pending_limit)
  uint32_t auto_approve_per_minute = 10;    // enroll=auto: approvals per minute at most
  uint32_t auto_approve_max_total = 100;    // enroll=auto: approvals per uwbd run at most
};

struct GatewayDevice {
  DeviceRecord record;
  std::optional<DeviceRole> hello_role;
  bool session = false;         // a handshake established opener and sealer
  FrameOpener opener{Direction::kUplink};
  std::optional<FrameSealer> sealer;
  PeerAddress endpoint;         // source of the last authenticated frame
  int64_t last_touch_ns = INT64_MIN / 2;  // mono time last_seen was last recorded
};

class RegistryListener {
 public:
  virtual ~RegistryListener() = default;
  // An approved board proved a new session: it needs its config.
  virtual void OnApprovedSession(GatewayDevice& dev, const Now& now) = 0;
  // enroll=auto allows approving this pending board: approve it as an operator change would.
  virtual void AutoApprove(uint64_t device_id) = 0;
};

class DeviceRegistry {
 public:
  using Done = std::function<void(Result<ControlReply>)>;

  DeviceRegistry(RegistryOptions options, const KeyPair& gateway_key, DatagramTransport& transport,
                 StoreExecutor& store, HistoryBatcher& history, DropCounters& drops,
                 SourceRateLimiter& answer_limiter, const Clock& clock, MetricsRegistry& metrics,
                 RegistryListener& listener);
  ~DeviceRegistry();
  DeviceRegistry(const DeviceRegistry&) = delete;
  DeviceRegistry& operator=(const DeviceRegistry&) = delete;

  // Start-up: the stored devices (no sessions).
  void Load(std::vector<DeviceRecord> records);
  void set_enroll_mode(EnrollMode mode) { options_.enroll = mode; }

  GatewayDevice* Find(uint64_t id);
  const GatewayDevice* Find(uint64_t id) const;
  const std::unordered_map<uint64_t, GatewayDevice>& devices() const { return devices_; }
  // Approved tags, in device-id order of the TDMA slots (SlotOf).
  uint32_t approved_tags() const;
  uint32_t SlotOf(const GatewayDevice& dev) const;

  // An unsealed Hello (already rate-limited per source).
  void OnHello(const FrameHeader& h, const v1::Hello& hello, const ReceivedDatagram& d, const Now& now);
  // A sealed frame no session opened (`why`: kNoSession, or kAuthFailed/kReplayed under the current
  // session): a handshake's proof, or a reason to ask the board for a Hello. `dev` may be null.
  void OnUnsessioned(GatewayDevice* dev, const FrameHeader& h, const ReceivedDatagram& d, RejectReason why,
                     const Now& now);
  // A frame that opened under `dev`'s session: moves its endpoint; records last-seen (at most once
  // a second). True if the device is approved and `up` should be handled; false (counted) if not.
  bool Accept(GatewayDevice& dev, const ReceivedDatagram& d, const v1::Uplink& up, const Now& now);

  // Operator changes. `done(result, changed)`: changed = the device's state or role changed.
  void Approve(uint64_t id, std::optional<DeviceRole> role, std::function<void(Result<ControlReply>, bool)> done);
  void Reject(uint64_t id, Done done);
  Result<ControlReply> Command(uint64_t id, BoardCommand command, uint32_t duration_ms);
  void OnCommandAck(const GatewayDevice& dev, const v1::CommandAck& ack);
  // The outcome of an approval RegistryListener::AutoApprove asked for: counted and logged; a board
  // that stays pending is told so.
  void AutoApproveDone(uint64_t id, const Result<ControlReply>& r);
  // Replaces a device's record with what the store returned (ConfigPublisher's acks).
  void UpdateRecord(const DeviceRecord& r);

  // Seals `msg` in the device's session and sends it to its endpoint. False if there is no session
  // or sending failed.
  bool SendDownlink(GatewayDevice& dev, const v1::Downlink& msg);
  void SendWelcome(GatewayDevice& dev, v1::EnrollmentResult result);

  void Tick(const Now& now);  // expires handshakes
  void RefreshMetrics();
  size_t pending_count() const { return pending_count_; }
  size_t open_handshakes() const { return handshakes_.size(); }

 private:
  void SendChallenge(uint64_t device_id, const HandshakeNonces* nonces, const ReceivedDatagram& cause);
  void OnProof(const PendingHandshake& hs, const FrameHeader& h, size_t payload_size, const PeerAddress& from,
               const Now& now);
  void PendingHelloStored(const DeviceHello& hello, const PendingHandshake& hs, uint64_t proof_counter,
                          const PeerAddress& from, Result<DeviceUpsert> up);
  void AfterPendingHello(GatewayDevice& dev, const Now& now);
  void EstablishSession(GatewayDevice& dev, const PendingHandshake& hs, uint64_t proof_counter,
                        const PeerAddress& from);
  bool AutoApproveAllowed(uint64_t id, int64_t now_ns);
  GatewayDevice& Add(uint64_t id);

  RegistryOptions options_;
  KeyPair key_;
  DatagramTransport& transport_;
  StoreExecutor& store_;
  HistoryBatcher& history_;
  DropCounters& drops_;
  SourceRateLimiter& answer_limiter_;
  const Clock& clock_;
  RegistryListener& listener_;

  std::unordered_map<uint64_t, GatewayDevice> devices_;
  size_t pending_count_ = 0;
  std::unordered_set<uint64_t> hello_in_flight_;  // new/pending boards whose Hello is being stored
  HandshakeTable handshakes_;
  uint32_t last_command_id_ = 0;
  std::deque<int64_t> auto_approvals_ns_;   // times of the auto approvals of the last minute
  uint32_t auto_approvals_total_ = 0;
  int64_t auto_cap_logged_ns_ = INT64_MIN / 2;

  // reused
  std::array<uint8_t, kMaxDatagramBytes> payload_{};
  std::array<uint8_t, kMaxDatagramBytes> tx_payload_{};
  std::array<uint8_t, kMaxDatagramBytes> tx_frame_{};
  v1::Uplink proof_;
  v1::Downlink downlink_;

  Counter* commands_sent_ = nullptr;
  Counter* challenges_sent_ = nullptr;
  Counter* hello_requests_sent_ = nullptr;
  Counter* sessions_established_ = nullptr;
  Counter* answers_suppressed_ = nullptr;
  Counter* auto_approvals_ = nullptr;
  Counter* auto_approvals_capped_ = nullptr;
  std::array<Counter*, 4> command_acks_{};  // by CommandResult (unspecified, done, rejected, unsupported)
  std::array<Gauge*, 3> devices_by_state_{};
};

}  // namespace uwb
