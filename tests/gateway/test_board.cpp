#include "tests/gateway/test_board.h"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <chrono>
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
KeyPair Pair(uint8_t seed) {
  (void)ProtocolInit();
  KeySeed s{};
  s.fill(seed);
  KeyPair p;
  (void)KeyPairFromSeed(s, &p);
  return p;
}
SessionKeys Keys(const KeyPair& board, const PublicKey& gw) {
  SessionKeys k;
  (void)BoardSessionKeys(board, gw, &k);
  return k;
}
}  // namespace

TestBoard::TestBoard(uint64_t device_id, uint8_t seed, const PublicKey& gateway_public, uint16_t gateway_port,
                     uint32_t epoch)
    : device_id_(device_id),
      key_(Pair(seed)),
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

std::vector<uint8_t> TestBoard::HelloFrame(v1::Role role) {
  v1::Uplink up;
  v1::Hello* h = up.add_items()->mutable_hello();
  h->set_device_id(device_id_);
  h->set_firmware_version("test-1.0");
  h->set_role(role);
  h->set_public_key(std::string(reinterpret_cast<const char*>(key_.public_key.data()), key_.public_key.size()));
  const std::string payload = up.SerializeAsString();
  std::vector<uint8_t> out(kMaxDatagramBytes);
  const auto n = sealer_.Hello(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(payload.data()), payload.size()), out);
  out.resize(n.ok() ? n.value() : 0);
  return out;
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
  return ::sendto(fd_, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&gateway_), sizeof gateway_) ==
         ssize_t(d.size());
}

bool TestBoard::Receive(v1::Downlink* out, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  std::array<uint8_t, 2048> buf{};
  std::array<uint8_t, kMaxDatagramBytes> plain{};
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, int(left.count())) <= 0) return false;
    const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
    if (n <= 0) continue;
    const OpenedFrame f = opener_.Open(std::span<const uint8_t>(buf.data(), size_t(n)), plain);
    if (f.kind != OpenedFrame::Kind::kSealed || !out->ParseFromArray(plain.data(), int(f.payload_size))) {
      ++rejected_;
      continue;
    }
    return true;
  }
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
