// TestBoard: a device-protocol board built directly on core/protocol and the protoc classes, for
// the gateway integration tests and bench/gateway_bench: Hello, sealed uplinks, receiving and
// opening downlinks, and deliberately bad datagrams (garbage, tampered, replayed, wrong key).
// The session handshake runs inside Receive(): a Challenge that answers the last HelloFrame() is
// answered with the proof, and the first downlink that opens under its keys makes them the
// session (SealedFrame() then seals with them). Before any session, SealedFrame() seals with the
// static crypto_kx keys (what a protocol-1 board would use): frames no gateway session opens.
// Blocking UDP on loopback, or in memory (set_outbox + Accept: the deterministic harness,
// tests/gateway/gateway_harness.h). Not thread-safe.
#pragma once

#include <netinet/in.h>

#include <cstdint>
#include <functional>
#include <span>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/protocol/frame_codec.h"
#include "core/protocol/handshake.h"
#include "core/protocol/session_keys.h"
#include "uwb/v1/device.pb.h"

namespace uwb::testing {

// Reads <state_dir>/gateway.pub (hex).
bool ReadGatewayPublicKey(const std::string& path, PublicKey* out);

class TestBoard {
 public:
  // `seed` makes the key pair deterministic; `epoch` the counter epoch (counter = epoch<<32 | n).
  TestBoard(uint64_t device_id, uint8_t seed, const PublicKey& gateway_public, uint16_t gateway_port,
            uint32_t epoch = 1);
  ~TestBoard();
  TestBoard(const TestBoard&) = delete;
  TestBoard& operator=(const TestBoard&) = delete;

  uint64_t device_id() const { return device_id_; }
  const KeyPair& key() const { return key_; }

  // Builds datagrams (not sent). Every HelloFrame() has a new board nonce.
  std::vector<uint8_t> HelloFrame(v1::Role role = v1::ROLE_TAG);
  std::vector<uint8_t> SealedFrame(const v1::Uplink& uplink);
  static v1::Uplink RangeUplink(uint32_t round, uint64_t board_ns, const std::vector<std::pair<uint32_t, float>>& ranges);

  // Sends to the gateway's UDP port, or hands the datagram to the outbox if one is set.
  bool Send(const std::vector<uint8_t>& datagram);
  // In-memory mode: every datagram Send() would send (the handshake's proof too) goes to `outbox`.
  void set_outbox(std::function<void(const std::vector<uint8_t>&)> outbox) { outbox_ = std::move(outbox); }
  // One downlink datagram received: a Challenge is answered (through Send), a sealed downlink that
  // opens fills *out and returns true; anything else is counted in rejected().
  bool Accept(std::span<const uint8_t> datagram, v1::Downlink* out);
  // Waits up to `timeout_ms` for a downlink that opens with the session keys; false on timeout.
  // Undecodable or rejected datagrams are skipped and counted in rejected().
  bool Receive(v1::Downlink* out, int timeout_ms);
  // Receives until a downlink with an item of `item_case` arrives (or the timeout).
  bool ReceiveItem(v1::DownlinkMessage::ItemCase item_case, v1::DownlinkMessage* out, int timeout_ms);
  uint64_t rejected() const { return rejected_; }
  uint64_t challenges() const { return challenges_; }          // answered with a proof
  uint64_t hello_requests() const { return hello_requests_; }  // empty Challenges received
  uint64_t sessions() const { return sessions_; }
  // Bytes of the last Challenge datagram received (0: none).
  size_t last_challenge_bytes() const { return last_challenge_bytes_; }
  // The last proof datagram sent (the sealed Hello answering a Challenge), for replay tests.
  const std::vector<uint8_t>& last_proof() const { return last_proof_; }
  // (downlink key, counter) of every sealed downlink opened, in order: the nonces the gateway used.
  const std::vector<std::pair<SessionKey, uint64_t>>& downlink_nonces() const { return downlink_nonces_; }
  int fd() const { return fd_; }
  // The session's keys: SealedFrame() seals with .tx (what the gateway opens uplinks with).
  const SessionKeys& session_keys() const { return session_; }
  // Binds the socket to 127.0.0.1:port (0: any) before anything is sent; false on failure.
  bool Bind(uint16_t port = 0);

 private:
  v1::Hello MakeHello(v1::Role role) const;
  bool HandleChallenge(const v1::Downlink& d);

  uint64_t device_id_;
  KeyPair key_;
  PublicKey gateway_public_;
  SessionKeys session_;
  FrameSealer sealer_;
  FrameOpener opener_{Direction::kDownlink};
  HandshakeNonce hello_nonce_{};
  v1::Role hello_role_ = v1::ROLE_TAG;
  bool hello_sent_ = false;
  std::optional<SessionKeys> candidate_;
  int fd_ = -1;
  sockaddr_in gateway_{};
  uint64_t rejected_ = 0;
  uint64_t challenges_ = 0;
  uint64_t hello_requests_ = 0;
  uint64_t sessions_ = 0;
  size_t last_challenge_bytes_ = 0;
  std::vector<uint8_t> last_proof_;
  std::vector<std::pair<SessionKey, uint64_t>> downlink_nonces_;
  std::function<void(const std::vector<uint8_t>&)> outbox_;
};

}  // namespace uwb::testing
