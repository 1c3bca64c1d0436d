// GatewaySession: the board's end of the device protocol (docs/protocol.md) over hal::Udp.
//
// Start(): loads the DeviceIdentity from storage (a factory-new board generates its key pair once
// and stores it), bumps and persists the counter epoch, derives the session keys from its key pair
// and the gateway's pinned public key, and installs them in a FrameOpener/FrameSealer.
// Service(now): drains every pending datagram (each is opened and classified; rejects are counted,
// never fatal), dispatches Welcome / ConfigPush / Command to the SessionHandler and acknowledges
// them (ConfigAck, CommandAck), sends the unsealed Hello every hello_interval until a Welcome
// ACCEPTED arrives (backing off while PENDING/REJECTED), and a Heartbeat every heartbeat_interval
// once welcomed.
// Queue()/Flush(): uplink items (RangeReport, PositionReport, ...) are batched up to 4 per datagram
// (the Uplink limit) and as long as the sealed datagram fits hal::kMaxDatagramBytes; Queue() flushes
// by itself when the next item would not fit. Nothing sealed is sent before the Welcome.
//
// Memory: fixed-size members (the nanopb Uplink/Downlink structs, ~7 KiB), no heap.
// Threading: one execution context. Ownership: udp, storage and handler are borrowed.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/common/status.h"
#include "core/protocol/frame_codec.h"
#include "core/protocol/session_keys.h"
#include "firmware/app/board_config.h"
#include "firmware/app/device_identity.h"
#include "firmware/app/record_store.h"
#include "firmware/hal/storage.h"
#include "firmware/hal/udp.h"
#include "uwb/v1/device.npb.h"

namespace uwb {

class SessionHandler {
 public:
  // Enrollment accepted: the gateway assigned `short_address`.
  virtual void OnWelcome(uint16_t short_address) = 0;
  // Validate and (atomically, between rounds) apply; the verdict goes back in the ConfigAck.
  virtual ConfigVerdict OnConfigPush(const uwb_v1_ConfigPush& push) = 0;
  virtual uwb_v1_CommandResult OnCommand(const uwb_v1_Command& command) = 0;
  virtual void FillHeartbeat(uwb_v1_Heartbeat* heartbeat) = 0;

 protected:
  ~SessionHandler() = default;
};

struct SessionSettings {
  uint64_t device_id = 0;
  uwb_v1_Role role = uwb_v1_Role_ROLE_TAG;
  uint32_t hardware_revision = 1;
  uint32_t capabilities = 0;
  PublicKey gateway_public_key{};
  int64_t hello_interval_ns = 1'000'000'000;
  int64_t hello_max_interval_ns = 30'000'000'000;
  int64_t heartbeat_interval_ns = 1'000'000'000;
};

struct SessionCounters {
  uint32_t datagrams_sent = 0;
  uint32_t datagrams_dropped = 0;  // hal::Udp refused (link down, queue full)
  uint32_t hellos = 0;
  uint32_t heartbeats = 0;
  uint32_t downlink_accepted = 0;
  uint32_t downlink_rejected = 0;  // FrameOpener rejects + undecodable payloads
  uint32_t config_pushes = 0;
  uint32_t commands = 0;
};

inline constexpr const char* kFirmwareVersion = "0.1.0";
// Identity records: RecordStore slot size in storage.
inline constexpr size_t kIdentitySlotBytes = 128;

class GatewaySession {
 public:
  GatewaySession(hal::Udp* udp, hal::Storage* storage, size_t identity_offset)
      : udp_(udp), identity_store_(storage, identity_offset, kIdentitySlotBytes) {}

  // See the top of the file. kInternal if keys cannot be generated or derived; the storage's error
  // if the identity cannot be persisted.
  Status Start(const SessionSettings& settings, SessionHandler* handler, int64_t now_ns);
  bool started() const { return started_; }
  bool welcomed() const { return identity_.welcomed; }
  uint16_t short_address() const { return identity_.short_address; }
  const PublicKey& public_key() const { return identity_.keys.public_key; }

  // Receives and handles datagrams, sends due Hello/Heartbeat. Returns the next time (ns) it wants
  // to run.
  int64_t Service(int64_t now_ns);

  Status Queue(const uwb_v1_UplinkMessage& item);
  Status Flush();
  size_t queued() const { return uplink_.items_count; }

  // Forgets identity (FACTORY_RESET): the next Start() generates a new key pair.
  Status EraseIdentity();

  const SessionCounters& counters() const { return counters_; }
  const OpenerCounters& opener_counters() const { return opener_.counters(); }

 private:
  void HandleDatagram(size_t len);
  void SendHello();
  void SendHeartbeat();
  void Ack(const uwb_v1_UplinkMessage& item);
  size_t EncodedSize(const uwb_v1_Uplink& u) const;

  hal::Udp* udp_;
  RecordStore identity_store_;
  SessionSettings settings_;
  SessionHandler* handler_ = nullptr;
  bool started_ = false;
  DeviceIdentity identity_;
  FrameOpener opener_{Direction::kDownlink, kMaxDatagramBytes};
  FrameSealer sealer_{Direction::kUplink, 0, SessionKey{}, 1};
  int64_t next_hello_ns_ = 0;
  int64_t hello_interval_ns_ = 0;
  int64_t next_heartbeat_ns_ = 0;
  uwb_v1_Uplink uplink_ = uwb_v1_Uplink_init_zero;
  uwb_v1_Downlink downlink_ = uwb_v1_Downlink_init_zero;
  std::array<uint8_t, kMaxDatagramBytes> rx_buf_{};
  std::array<uint8_t, kMaxDatagramBytes> payload_buf_{};
  std::array<uint8_t, kMaxDatagramBytes> tx_buf_{};
  SessionCounters counters_;
};

}  // namespace uwb
