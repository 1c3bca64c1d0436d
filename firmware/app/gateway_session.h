// GatewaySession: the board's end of the device protocol (docs/protocol.md) over hal::Udp.
//
// Start(): loads the DeviceIdentity from storage (a factory-new board generates its key pair once
// and stores it) and bumps and persists the counter epoch. It has no session yet.
// Session handshake (core/protocol/handshake.h, docs/protocol.md): the board sends an unsealed Hello
// with a new random board nonce; each Challenge that echoes the nonce gives a candidate session (keys
// from the board's key pair, the pinned gateway key and both nonces; at most kCandidates, duplicates
// of a gateway nonce ignored), answered with a proof: the Hello again, sealed under the candidate.
// The first downlink frame that opens under a candidate (the gateway's Welcome) makes it the session.
// Challenges are unauthenticated: one that is forged or replayed gives a candidate nothing opens, and
// the current session stays until a new one is proven. A Challenge with empty nonces (the gateway
// has no session for the board, e.g. after a restart) makes the board say Hello again, at most once
// per hello_interval.
// Service(now): drains every pending datagram (each is opened and classified; rejects are counted,
// never fatal), dispatches Welcome / ConfigPush / Command / TagSchedule / BoardSettings / OtaOffer / OtaChunk to the
// SessionHandler and acknowledges ConfigPush, Command, TagSchedule and BoardSettings (ConfigAck, CommandAck,
// TagScheduleAck, BoardSettingsAck; the OTA
// messages are answered by the board's OtaAgent), sends the Hello every hello_interval until it has a session and a
// Welcome ACCEPTED (backing off while PENDING/REJECTED), and a Heartbeat every heartbeat_interval
// once welcomed.
// Counters: every sealed frame of a boot, under any session's key, takes the next value of one
// counter that starts at epoch << 32 | 1, so no (key, counter) pair can repeat on the board.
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
#include "core/protocol/handshake.h"
#include "core/protocol/session_keys.h"
#include "firmware/app/board_config.h"
#include "firmware/app/device_identity.h"
#include "firmware/app/record_store.h"
#include "firmware/app/uplink_sink.h"
#include "firmware/hal/storage.h"
#include "firmware/hal/udp.h"
#include "uwb/v1/device.npb.h"

namespace uwb {

class SessionHandler {
 public:
  // Enrollment accepted: the gateway assigned `short_address`.
  virtual void OnWelcome(uint16_t short_address) = 0;
  // Validate and (atomically, between rounds) apply; the verdict goes back in the ConfigAck
  // (ConfigResultOf, board_config.h; the message, static, as its error_detail). `*ack` (true on
  // entry) set false: no ConfigAck for this push (a part of a multi-part revision whose other
  // parts are still missing, or of an older revision).
  virtual Status OnConfigPush(const uwb_v1_ConfigPush& push, bool* ack) = 0;
  virtual uwb_v1_CommandResult OnCommand(const uwb_v1_Command& command) = 0;
  // Validate and (between rounds) apply a per-tag schedule; the verdict goes back in the
  // TagScheduleAck (TagScheduleAckOf, tag_schedule.h), with the TagSchedule's sequence.
  virtual Status OnTagSchedule(const uwb_v1_TagSchedule& schedule) = 0;
  // Validate, persist and apply the board's own settings (board_settings.h); the verdict goes back
  // in the BoardSettingsAck (BoardSettingsAckOf), with the BoardSettings' sequence.
  virtual Status OnBoardSettings(const uwb_v1_BoardSettings& settings) = 0;
  virtual void FillHeartbeat(uwb_v1_Heartbeat* heartbeat) = 0;
  // Firmware updates (ota_agent.h): the board answers with OtaStatus / OtaChunkRequest uplinks of
  // its own (no ack from the session).
  virtual void OnOtaOffer(const uwb_v1_OtaOffer& offer) = 0;
  virtual void OnOtaChunk(const uwb_v1_OtaChunk& chunk) = 0;

 protected:
  ~SessionHandler() = default;
};

struct SessionSettings {
  uint64_t device_id = 0;
  uwb_v1_Role role = uwb_v1_Role_ROLE_TAG;
  uint32_t hardware_revision = 1;
  uint32_t capabilities = 0;
  const char* firmware_version = nullptr;  // Hello.firmware_version; null: kFirmwareVersion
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
  uint32_t tag_schedules = 0;      // TagSchedules received (each answered with a TagScheduleAck)
  uint32_t board_settings = 0;     // BoardSettings received (each answered with a BoardSettingsAck)
  uint32_t ota_messages = 0;       // OtaOffers and OtaChunks received
  uint32_t challenges = 0;         // Challenges that matched the current Hello (candidates made)
  uint32_t sessions = 0;           // sessions established (a candidate opened a downlink frame)
  uint32_t hello_requests = 0;     // Challenges with empty nonces (the gateway asked for a Hello)
};

// The factory image's version (slot 0 carries no image header; an updated board reports its
// image header's version, ota_agent.h).
inline constexpr const char* kFirmwareVersion = "0.1.0";
// Identity records: RecordStore slot size in storage.
inline constexpr size_t kIdentitySlotBytes = 128;

class GatewaySession final : public UplinkSink {
 public:
  GatewaySession(hal::Udp* udp, hal::Storage* storage, size_t identity_offset)
      : udp_(udp), identity_store_(storage, identity_offset, kIdentitySlotBytes) {}

  // See the top of the file. kInternal if keys cannot be generated or derived; the storage's error
  // if the identity cannot be persisted.
  Status Start(const SessionSettings& settings, SessionHandler* handler, int64_t now_ns);
  bool started() const { return started_; }
  // Loads the stored identity, or generates and persists a new key pair if there is none (a
  // factory-new board's first boot), without starting a session: the board's public key is then
  // known to its console before it is provisioned. Start() does the same first. Errors as Start().
  Status LoadIdentity();
  bool has_identity() const { return has_identity_; }
  // Welcomed (enrolled, persisted across reboots) and in a session now: uplinks can be sent.
  bool welcomed() const { return identity_.welcomed && session_; }
  bool accepting_reports() const override { return welcomed(); }
  // Enrolled with the gateway at some point (persisted): the short address is meaningful.
  bool enrolled() const { return identity_.welcomed; }
  bool in_session() const { return session_; }
  uint16_t short_address() const { return identity_.short_address; }
  const PublicKey& public_key() const { return identity_.keys.public_key; }  // has_identity() first

  // Receives and handles datagrams, sends due Hello/Heartbeat. Returns the next time (ns) it wants
  // to run.
  int64_t Service(int64_t now_ns);

  Status Queue(const uwb_v1_UplinkMessage& item) override;
  Status Flush() override;
  size_t queued() const { return uplink_.items_count; }

  // Forgets identity (FACTORY_RESET): the next Start() generates a new key pair.
  Status EraseIdentity();

  const SessionCounters& counters() const { return counters_; }
  const OpenerCounters& opener_counters() const { return opener_.counters(); }

 private:
  static constexpr size_t kCandidates = 2;
  struct Candidate {
    bool active = false;
    HandshakeNonce gateway_nonce{};
    FrameOpener opener{Direction::kDownlink, kMaxDatagramBytes};
    FrameSealer sealer{Direction::kUplink, 0, SessionKey{}, 1};
  };

  void HandleDatagram(size_t len, int64_t now_ns);
  void HandleChallenge(size_t payload_size, int64_t now_ns);
  // Opens a sealed frame with a candidate (adopting the first that opens it) or the session.
  OpenedFrame OpenSealed(size_t len);
  void HandleDownlink(size_t payload_size);
  Result<size_t> SealNext(FrameSealer* sealer, std::span<const uint8_t> payload);
  void SendHello(int64_t now_ns);
  void SendProof(Candidate* c);
  bool EncodeHello(size_t* size);
  void SendHeartbeat();
  void Ack(const uwb_v1_UplinkMessage& item);
  size_t EncodedSize(const uwb_v1_Uplink& u) const;

  hal::Udp* udp_;
  RecordStore identity_store_;
  SessionSettings settings_;
  std::array<char, 24> firmware_version_{};
  SessionHandler* handler_ = nullptr;
  bool started_ = false;
  bool has_identity_ = false;
  DeviceIdentity identity_;
  FrameOpener opener_{Direction::kDownlink, kMaxDatagramBytes};
  FrameSealer sealer_{Direction::kUplink, 0, SessionKey{}, 1};
  FrameSealer hello_sealer_{Direction::kUplink, 0, SessionKey{}, 1};  // unsealed Hello frames only
  bool session_ = false;
  uint64_t next_counter_ = 1;       // of every sealed or Hello frame this boot
  HandshakeNonce hello_nonce_{};    // of the last unsealed Hello
  bool hello_sent_ = false;
  bool rehello_ = false;            // the gateway asked for a Hello while we have a session
  int64_t last_hello_ns_ = 0;
  std::array<Candidate, kCandidates> candidates_{};
  size_t next_candidate_ = 0;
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
