// HandshakeTable: the gateway's open session handshakes (docs/protocol.md, "Session handshake"):
// for every Challenge sent, the keys the board must prove, until the proof arrives or the entry
// expires. Bounded: at most `per_device` open handshakes per device id (the newest are kept, so a
// replayed Hello cannot keep a real board's fresh Challenge out) and `capacity` in all (the oldest
// go first); entries live `lifetime_ns`.
//
// A proof is a sealed uplink frame that opens under one of the device's handshake keys; Prove()
// removes that entry, so one handshake establishes at most one session (the gateway never makes a
// second sealer for the same keys).
//
// Plain single-threaded class driven by explicit now_ns; owns copies of the session keys and wipes
// them when an entry goes. Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

#include "core/protocol/frame_header.h"
#include "core/protocol/handshake.h"
#include "core/protocol/session_keys.h"

namespace uwb {

struct PendingHandshake {
  uint64_t device_id = 0;
  PublicKey board_public{};
  HandshakeNonces nonces;
  SessionKeys keys;  // the gateway's: rx opens the board's proof, tx seals the session's downlink
  int64_t expires_ns = 0;
};

class HandshakeTable {
 public:
  explicit HandshakeTable(size_t capacity = 4096, size_t per_device = 4, int64_t lifetime_ns = 10'000'000'000);
  ~HandshakeTable();
  HandshakeTable(const HandshakeTable&) = delete;
  HandshakeTable& operator=(const HandshakeTable&) = delete;

  // Adds an open handshake (expires at now_ns + lifetime).
  void Add(const PublicKey& board_public, uint64_t device_id, const HandshakeNonces& nonces,
           const SessionKeys& keys, int64_t now_ns);
  // True if the device has an open, unexpired handshake.
  bool Has(uint64_t device_id, int64_t now_ns) const;
  // Tries every open handshake of header.device_id on the sealed uplink `datagram`. On success the
  // plaintext is in payload_out[0, *payload_size) and the entry is removed and returned.
  std::optional<PendingHandshake> Prove(const FrameHeader& header, std::span<const uint8_t> datagram,
                                        std::span<uint8_t> payload_out, size_t* payload_size, int64_t now_ns);
  // Drops expired entries.
  void Expire(int64_t now_ns);
  size_t size() const { return count_; }

 private:
  struct Entry {
    PendingHandshake h;
    uint64_t seq = 0;
  };
  void Erase(std::vector<Entry>& list, size_t i);
  void EvictOldest();

  size_t capacity_;
  size_t per_device_;
  int64_t lifetime_ns_;
  size_t count_ = 0;
  uint64_t next_seq_ = 1;
  std::unordered_map<uint64_t, std::vector<Entry>> by_device_;  // oldest first
  std::deque<std::pair<uint64_t, uint64_t>> order_;              // (device id, seq), oldest first; may hold gone ones
};

}  // namespace uwb
