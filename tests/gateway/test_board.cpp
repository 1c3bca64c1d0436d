#include "tests/gateway/test_board.h"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "core/protocol/protocol_init.h"

namespace uwb::testing {

bool ReadGatewayPublicKey(const std::string& path, PublicKey* out) {
  std::ifstream in(path);
  std::string hex;
  if (!(in >> hex) || hex.size() != 64) return false;
  for (size_t i = 0; i < 32; ++i) (*out)[i] = static_cast<uint8_t>(std::stoul(hex.substr(2 * i, 2), nullptr, 16));
  return true;
}

namespace {
// A test board that cannot make its keys cannot test anything: stop at once, saying why.
void MustOk(const Status& s, const char* what) {
  if (s.ok()) return;
  std::fprintf(stderr, "test_board: %s: %s\n", what, s.ToString().c_str());
  std::abort();
}
KeyPair Pair(uint8_t seed) {
  MustOk(ProtocolInit(), "ProtocolInit");
  KeySeed s{};
  s.fill(seed);
  KeyPair p;
  MustOk(KeyPairFromSeed(s, &p), "KeyPairFromSeed");
  return p;
}
SessionKeys Keys(const KeyPair& board, const PublicKey& gw) {
  SessionKeys k;
  MustOk(BoardSessionKeys(board, gw, &k), "BoardSessionKeys");
  return k;
}
}  // namespace

TestBoard::TestBoard(uint64_t device_id, uint8_t seed, const PublicKey& gateway_public, uint16_t gateway_port,
                     uint32_t epoch)
    : device_id_(device_id),
      key_(Pair(seed)),
      gateway_public_(gateway_public),
      session_(Keys(key_, gateway_public)),
      sealer_(Direction::kUplink, device_id, session_.tx, (uint64_t(epoch) << 32) | 1) {
  opener_.SetSession(device_id, session_.rx);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  gateway_.sin_family = AF_INET;
  gateway_.sin_port = htons(gateway_port);
  gateway_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const int buf = 4 << 20;
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
}

TestBoard::~TestBoard() {
  if (fd_ >= 0) ::close(fd_);
}

bool TestBoard::Bind(uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return ::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
}

v1::Hello TestBoard::MakeHello(v1::Role role) const {
  v1::Hello h;
  h.set_device_id(device_id_);
  h.set_firmware_version("test-1.0");
  h.set_role(role);
  h.set_public_key(std::string(reinterpret_cast<const char*>(key_.public_key.data()), key_.public_key.size()));
  h.set_board_nonce(std::string(reinterpret_cast<const char*>(hello_nonce_.data()), hello_nonce_.size()));
  return h;
}

std::vector<uint8_t> TestBoard::HelloFrame(v1::Role role) {
  MustOk(RandomNonce(&hello_nonce_), "RandomNonce");
  hello_role_ = role;
  hello_sent_ = true;
  candidate_.reset();
  v1::Uplink up;
  *up.add_items()->mutable_hello() = MakeHello(role);
  const std::string payload = up.SerializeAsString();
  std::vector<uint8_t> out(kMaxDatagramBytes);
  const auto n = sealer_.Hello(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(payload.data()), payload.size()), out);
  out.resize(n.ok() ? n.value() : 0);
  return out;
}

bool TestBoard::HandleChallenge(const v1::Downlink& d) {
  if (d.items_size() != 1 || !d.items(0).has_challenge()) return false;
  const v1::Challenge& c = d.items(0).challenge();
  if (c.board_nonce().empty() && c.gateway_nonce().empty()) {
    ++hello_requests_;
    return true;
  }
  if (!hello_sent_ || c.board_nonce().size() != kHandshakeNonceBytes ||
      c.gateway_nonce().size() != kHandshakeNonceBytes ||
      std::memcmp(c.board_nonce().data(), hello_nonce_.data(), kHandshakeNonceBytes) != 0) {
    return false;
  }
  HandshakeNonces n;
  n.board = hello_nonce_;
  std::memcpy(n.gateway.data(), c.gateway_nonce().data(), kHandshakeNonceBytes);
  SessionKeys k;
  if (!BoardHandshakeKeys(key_, gateway_public_, n, &k).ok()) return false;
  candidate_ = k;
  // The proof: the Hello again, sealed under the candidate's uplink key.
  FrameSealer proof_sealer(Direction::kUplink, device_id_, k.tx, sealer_.next_counter());
  v1::Uplink up;
  *up.add_items()->mutable_hello() = MakeHello(hello_role_);
  const std::string payload = up.SerializeAsString();
  std::vector<uint8_t> out(kMaxDatagramBytes);
  const auto sealed =
      proof_sealer.Seal(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(payload.data()), payload.size()), out);
  if (!sealed.ok()) return false;
  out.resize(sealed.value());
  sealer_.AdvanceTo(proof_sealer.next_counter());
  ++challenges_;
  last_proof_ = out;
  return Send(out);
}

std::vector<uint8_t> TestBoard::SealedFrame(const v1::Uplink& uplink) {
  const std::string payload = uplink.SerializeAsString();
  std::vector<uint8_t> out(kMaxDatagramBytes);
  const auto n = sealer_.Seal(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(payload.data()), payload.size()), out);
  out.resize(n.ok() ? n.value() : 0);
  return out;
}

v1::Uplink TestBoard::RangeUplink(uint32_t round, uint64_t board_ns,
                                  const std::vector<std::pair<uint32_t, float>>& ranges) {
  v1::Uplink up;
  v1::RangeReport* r = up.add_items()->mutable_range_report();
  r->set_round_id(round);
  r->set_board_timestamp_ns(board_ns);
  for (const auto& [anchor, range] : ranges) {
    v1::RangeMeasurement* m = r->add_measurements();
    m->set_anchor_id(anchor);
    m->set_range_m(range);
    m->set_rx_dbm(-80);
    m->set_fp_dbm(-81);
    m->set_status(v1::RANGE_STATUS_OK);
  }
  return up;
}

bool TestBoard::Send(const std::vector<uint8_t>& d) {
  if (outbox_) {
    outbox_(d);
    return true;
  }
  return ::sendto(fd_, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&gateway_), sizeof gateway_) ==
         ssize_t(d.size());
}

bool TestBoard::Receive(v1::Downlink* out, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  std::array<uint8_t, 2048> buf{};
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, int(left.count())) <= 0) return false;
    const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
    if (n <= 0) continue;
    if (Accept(std::span<const uint8_t>(buf.data(), size_t(n)), out)) return true;
  }
}

bool TestBoard::Accept(std::span<const uint8_t> datagram, v1::Downlink* out) {
  std::array<uint8_t, kMaxDatagramBytes> plain{};
  FrameHeader h;
  if (ParseFrameHeader(datagram, &h) == HeaderError::kNone && !h.sealed()) {
    FrameOpener unsealed(Direction::kDownlink);
    const OpenedFrame f = unsealed.Open(datagram, plain);
    v1::Downlink d;
    if (f.kind == OpenedFrame::Kind::kChallenge && d.ParseFromArray(plain.data(), int(f.payload_size))) {
      last_challenge_bytes_ = datagram.size();
      if (HandleChallenge(d)) return false;
    }
    ++rejected_;
    return false;
  }
  OpenedFrame f;
  if (candidate_) {
    FrameOpener c(Direction::kDownlink);
    c.SetSession(device_id_, candidate_->rx);
    f = c.Open(datagram, plain);
    if (f.ok()) {  // the gateway proved the candidate: it is the session now
      opener_ = c;
      session_ = *candidate_;
      sealer_ = FrameSealer(Direction::kUplink, device_id_, session_.tx, sealer_.next_counter());
      candidate_.reset();
      ++sessions_;
    }
  }
  if (!f.ok()) f = opener_.Open(datagram, plain);
  if (f.kind != OpenedFrame::Kind::kSealed || !out->ParseFromArray(plain.data(), int(f.payload_size))) {
    ++rejected_;
    return false;
  }
  downlink_nonces_.emplace_back(session_.rx, f.header.counter);
  return true;
}

bool TestBoard::ReceiveItem(v1::DownlinkMessage::ItemCase item_case, v1::DownlinkMessage* out, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  v1::Downlink d;
  while (std::chrono::steady_clock::now() < deadline) {
    const int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count());
    if (!Receive(&d, std::max(left, 1))) return false;
    for (const auto& m : d.items()) {
      if (m.item_case() == item_case) {
        *out = m;
        return true;
      }
    }
  }
  return false;
}

}  // namespace uwb::testing
