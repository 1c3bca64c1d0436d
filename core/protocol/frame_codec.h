// FrameSealer and FrameOpener: the sending and receiving ends of one device-protocol session,
// combining the header (frame_header.h), sealing (frame_seal.h) and replay protection
// (replay_window.h). They see payloads as opaque bytes; encoding the Uplink/Downlink protobuf is the
// caller's job (nanopb on a board, protoc C++ on the gateway).
//
// A receiver never crashes and never stops on bad input: Open() classifies every datagram as accepted
// or rejected for exactly one RejectReason, counts it, and the caller goes on with the next one.
//
// Requires ProtocolInit(). Fixed size, no heap, no I/O. Not thread-safe: one thread per object.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "core/protocol/frame_header.h"
#include "core/protocol/frame_seal.h"
#include "core/protocol/replay_window.h"
#include "core/protocol/session_keys.h"

namespace uwb {

// Why a datagram was rejected; checked in this order.
enum class RejectReason : uint8_t {
  kTooLarge = 0,       // datagram > max size, or the caller's payload buffer is too small for it
  kTruncated,          // shorter than the header, or a sealed frame shorter than header + tag
  kBadMagic,
  kBadVersion,         // protocol version this receiver does not speak
  kBadFlags,           // unknown flag bits, or sealed and hello both set
  kWrongDirection,     // e.g. a downlink frame arriving at the gateway
  kWrongDevice,        // device id differs from the session's
  kUnsealedNotHello,   // unsealed frame without the hello flag
  kNoSession,          // sealed frame but no session key installed
  kReplayed,           // counter duplicate or older than the replay window
  kAuthFailed,         // ChaCha20-Poly1305 tag did not verify
  kCount,
};

// Short lower-case name, e.g. "auth_failed". Never null.
const char* RejectReasonName(RejectReason reason);

struct OpenerCounters {
  uint64_t received = 0;         // every call of Open()
  uint64_t accepted_sealed = 0;  // authenticated, fresh sealed frames
  uint64_t accepted_hello = 0;   // unsealed Hello (uplink) or Challenge (downlink) frames: unauthenticated!
  std::array<uint64_t, static_cast<size_t>(RejectReason::kCount)> rejected{};

  uint64_t rejected_total() const;
  uint64_t of(RejectReason r) const { return rejected[static_cast<size_t>(r)]; }
};

struct OpenedFrame {
  // kHello: an unsealed uplink Hello; kChallenge: an unsealed downlink Challenge (handshake.h). Both
  // are unauthenticated claims.
  enum class Kind : uint8_t { kRejected, kSealed, kHello, kChallenge };
  Kind kind = Kind::kRejected;
  RejectReason reason = RejectReason::kCount;  // meaningful when kind == kRejected
  FrameHeader header;                          // meaningful when the header parsed
  size_t payload_size = 0;                     // bytes written to the payload buffer

  bool ok() const { return kind != Kind::kRejected; }
};

class FrameOpener {
 public:
  // Receives frames travelling in `direction`: Direction::kUplink at the gateway, kDownlink on a
  // board. Datagrams longer than `max_datagram_bytes` are rejected as kTooLarge.
  explicit FrameOpener(Direction direction, size_t max_datagram_bytes = kMaxDatagramBytes);

  // Installs the session of `device_id`: sealed frames are opened with `rx_key`, frames of other
  // device ids are rejected (kWrongDevice). Resets the replay window unless `keep_replay_state`.
  void SetSession(uint64_t device_id, const SessionKey& rx_key, bool keep_replay_state = false);
  // No session: only unsealed frames are accepted (from any device id); sealed ones are kNoSession.
  void ClearSession();
  bool has_session() const { return has_session_; }

  // The session's replay window (the gateway marks a handshake's proof counter as seen).
  const ReplayWindow& replay_window() const { return window_; }
  ReplayWindow& replay_window() { return window_; }

  // Classifies `datagram`. On success the payload (protobuf bytes) is in payload_out[0, size):
  // decrypted for a sealed frame, copied for a Hello/Challenge frame. Those are NOT authenticated and
  // do not touch the replay window; the caller must treat their content as a claim only. On rejection
  // payload_out holds no plaintext. Never fails in any other way.
  OpenedFrame Open(std::span<const uint8_t> datagram, std::span<uint8_t> payload_out);

  const OpenerCounters& counters() const { return counters_; }

 private:
  OpenedFrame Reject(RejectReason reason, const FrameHeader& header);

  Direction direction_;
  size_t max_datagram_bytes_;
  bool has_session_ = false;
  uint64_t device_id_ = 0;
  SessionKey rx_key_{};
  ReplayWindow window_;
  OpenerCounters counters_;
};

class FrameSealer {
 public:
  // Sends frames of `device_id` in `direction` sealed with `tx_key`, numbering them from
  // `next_counter`. The counter must never repeat for this key and direction (keys are new for every
  // session, docs/protocol.md "Counters"); it must not be 0 (reserved: "nothing sent").
  FrameSealer(Direction direction, uint64_t device_id, const SessionKey& tx_key,
              uint64_t next_counter);

  // Seals `payload` into `out` with the next counter; returns the datagram size. The counter
  // advances only on success. kOutOfRange if the datagram would exceed kMaxDatagramBytes,
  // kResourceExhausted if `out` is too small or the counter is exhausted.
  Result<size_t> Seal(std::span<const uint8_t> payload, std::span<uint8_t> out);

  // An unsealed Hello frame (uplink only, else kFailedPrecondition) with the next counter: header
  // then `payload` (an Uplink holding Hello items). Same size rules as Seal().
  Result<size_t> Hello(std::span<const uint8_t> payload, std::span<uint8_t> out);

  uint64_t next_counter() const { return next_counter_; }
  // Moves the next counter forward to `counter`; never back (so a counter still cannot repeat).
  void AdvanceTo(uint64_t counter) {
    if (counter > next_counter_) next_counter_ = counter;
  }
  uint64_t device_id() const { return device_id_; }

 private:
  Direction direction_;
  uint64_t device_id_;
  SessionKey tx_key_;
  uint64_t next_counter_;
};

// An unsealed Challenge frame (gateway -> board, flags HELLO | DOWNLINK, counter 0: it is not
// authenticated and not numbered): header then `payload` (a Downlink holding one Challenge item).
// kOutOfRange if it would exceed kMaxDatagramBytes, kResourceExhausted if `out` is too small.
Result<size_t> EncodeChallengeFrame(uint64_t device_id, std::span<const uint8_t> payload, std::span<uint8_t> out);

}  // namespace uwb
