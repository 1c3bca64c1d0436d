// Attacks on the device protocol from the same network, against an in-process Gateway over real
// loopback UDP and a real SQLite file (issue 9, items 1 and 2):
//  - a captured Hello (and a captured proof) replayed from another address never moves a board's
//    downlink, and what the attacker gets back is never larger than what it sent;
//  - whatever happens to the database between runs (settings rows deleted or corrupted, the same
//    backup restored twice, a zero-byte file), no (key, nonce) pair is ever used twice downlink.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sqlite3.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <future>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/protocol/frame_header.h"
#include "tests/gateway/gateway_rig.h"
#include "tests/gateway/test_board.h"
#include "tests/support/sqlite_util.h"

namespace uwb::testing {
namespace {

constexpr uint64_t kTag = 0x7A6;

Result<ControlReply> Wait(std::future<Result<ControlReply>> f) {
  if (f.wait_for(std::chrono::seconds(5)) != std::future_status::ready) return Status(StatusCode::kUnavailable, "timeout");
  return f.get();
}

// A plain UDP socket on loopback: the attacker.
class Peer {
 public:
  explicit Peer(uint16_t gateway_port) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    to_.sin_family = AF_INET;
    to_.sin_port = htons(gateway_port);
    to_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~Peer() { ::close(fd_); }
  void Send(const std::vector<uint8_t>& d) {
    if (::sendto(fd_, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&to_), sizeof to_) == ssize_t(d.size())) {
      sent_bytes += d.size();
    }
  }
  // Everything that arrives until `quiet_ms` pass without a datagram.
  std::vector<std::vector<uint8_t>> Drain(int quiet_ms) {
    std::vector<std::vector<uint8_t>> out;
    std::vector<uint8_t> buf(2048);
    for (;;) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, quiet_ms) <= 0) return out;
      const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
      if (n <= 0) continue;
      out.emplace_back(buf.begin(), buf.begin() + n);
      received_bytes += size_t(n);
    }
  }
  size_t sent_bytes = 0;
  size_t received_bytes = 0;

 private:
  int fd_ = -1;
  sockaddr_in to_{};
};

v1::Uplink AckOf(uint32_t revision) {
  v1::Uplink ack;
  ack.add_items()->mutable_config_ack()->set_revision(revision);
  ack.mutable_items(0)->mutable_config_ack()->set_result(v1::CONFIG_RESULT_APPLIED);
  return ack;
}

// Hello -> Challenge -> proof -> Welcome ACCEPTED -> ConfigPush, acked. Returns the revision.
uint32_t Enroll(TestBoard& tag, const std::vector<uint8_t>& hello) {
  EXPECT_TRUE(tag.Send(hello));
  v1::DownlinkMessage m;
  EXPECT_TRUE(tag.ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 3000));
  EXPECT_EQ(m.welcome().result(), v1::ENROLLMENT_RESULT_ACCEPTED);
  EXPECT_TRUE(tag.ReceiveItem(v1::DownlinkMessage::kConfigPush, &m, 3000));
  const uint32_t rev = m.config_push().revision();
  EXPECT_TRUE(tag.Send(tag.SealedFrame(AckOf(rev))));
  return rev;
}

TEST(GatewaySecurity, ReplayedHelloAndProofFromAnotherAddressNeverMoveTheDownlink) {
  GatewayRig rig("uwbd-sec");
  Gateway g(rig.options, rig.key, &rig.metrics, &rig.hub);
  const Status started = g.Start();
  ASSERT_TRUE(started.ok()) << started.ToString();

  TestBoard tag(kTag, 3, rig.key.public_key, g.udp_port());
  const std::vector<uint8_t> captured_hello = tag.HelloFrame(v1::ROLE_TAG);
  Enroll(tag, captured_hello);
  const std::vector<uint8_t> captured_proof = tag.last_proof();
  ASSERT_FALSE(captured_proof.empty());
  ASSERT_EQ(g.dropped(DropReason::kBadProof), 0u);

  // The attacker replays what it captured, from its own address: Hellos (paced below the Hello
  // rate limit, so every one is answered) and the proof.
  Peer attacker(g.udp_port());
  for (int i = 0; i < 8; ++i) {
    attacker.Send(captured_hello);
    attacker.Send(captured_proof);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  const auto to_attacker = attacker.Drain(300);

  // Downlink still goes to the board: a command and a new config revision.
  const Result<ControlReply> c = Wait(g.SendCommand(kTag, BoardCommand::kIdentify, 100));
  ASSERT_TRUE(c.ok()) << c.status().message();
  v1::DownlinkMessage m;
  ASSERT_TRUE(tag.ReceiveItem(v1::DownlinkMessage::kCommand, &m, 2000));
  EXPECT_EQ(m.command().command_id(), c->command_id);
  ASSERT_TRUE(Wait(g.SetSiteSettings(R"({"rate_hz": 5})")).ok());
  ASSERT_TRUE(tag.ReceiveItem(v1::DownlinkMessage::kConfigPush, &m, 2000));
  const auto after = attacker.Drain(300);

  // The attacker got Challenges only: unsealed, never larger than the Hello that caused them, and
  // nothing sealed (no Welcome, ConfigPush or Command).
  size_t challenges = 0;
  for (const auto* batch : {&to_attacker, &after}) {
    for (const auto& d : *batch) {
      FrameHeader h;
      ASSERT_EQ(ParseFrameHeader(d, &h), HeaderError::kNone);
      EXPECT_FALSE(h.sealed()) << "a sealed downlink reached the attacker";
      EXPECT_TRUE(h.hello() && h.direction() == Direction::kDownlink);
      EXPECT_LE(d.size(), captured_hello.size());
      ++challenges;
    }
  }
  EXPECT_EQ(challenges, 8u);
  EXPECT_LE(attacker.received_bytes, attacker.sent_bytes) << "amplification";
  std::printf("attacker sent %zu bytes, got %zu bytes back (%.2fx), %zu Challenges\n", attacker.sent_bytes,
              attacker.received_bytes, double(attacker.received_bytes) / double(attacker.sent_bytes), challenges);
  // The replayed proofs did not open under any open handshake and made no session.
  const std::string metrics = rig.metrics.RenderPrometheus();
  EXPECT_NE(metrics.find("uwbd_sessions_established_total 1\n"), std::string::npos) << metrics;
  EXPECT_GE(g.dropped(DropReason::kReplayed) + g.dropped(DropReason::kAuthFailed), 8u);
  g.Stop();
}

TEST(GatewaySecurity, AKnownBoardWithoutASessionIsAskedForAHelloWithASmallerAnswer) {
  GatewayRig rig("uwbd-sec");
  auto g = std::make_unique<Gateway>(rig.options, rig.key, &rig.metrics, &rig.hub);
  const Status started = g->Start();
  ASSERT_TRUE(started.ok()) << started.ToString();
  const uint16_t port = g->udp_port();
  TestBoard tag(kTag, 3, rig.key.public_key, port);
  Enroll(tag, tag.HelloFrame(v1::ROLE_TAG));
  g->Stop();
  MetricsRegistry metrics2;
  PositionHub hub2(&metrics2);
  rig.options.udp_port = port;
  g = std::make_unique<Gateway>(rig.options, rig.key, &metrics2, &hub2);
  ASSERT_TRUE(g->Start().ok());
  // The board's frames of the old session open under nothing: it is asked for a Hello, with a
  // datagram smaller than its own (an empty sealed frame, the smallest there is).
  const std::vector<uint8_t> smallest = tag.SealedFrame(v1::Uplink());
  ASSERT_EQ(smallest.size(), kFrameHeaderBytes + 16);
  ASSERT_TRUE(tag.Send(smallest));
  v1::Downlink d;
  EXPECT_FALSE(tag.Receive(&d, 300));  // nothing sealed: only the request
  EXPECT_EQ(tag.hello_requests(), 1u);
  EXPECT_LE(tag.last_challenge_bytes(), smallest.size());
  EXPECT_EQ(g->dropped(DropReason::kNoSession), 1u);
  // The board says Hello and proves a new session; its data is accepted again.
  Enroll(tag, tag.HelloFrame(v1::ROLE_TAG));
  EXPECT_EQ(tag.sessions(), 2u);
  g->Stop();
}

// enroll=auto: 12 forged boards (each with its own key pair, so each proves its handshake) are
// approved only up to the per-minute cap; then the total cap; the rest stay pending, counted.
// Auto-enrolment caps and refused site settings: tests/gateway/gateway_core_test.cpp (harness).

// --- downlink nonces never repeat, whatever the database went through ---

void CopyDb(const std::string& from_dir, const std::string& to_dir) {
  namespace fs = std::filesystem;
  fs::create_directories(to_dir);
  for (const char* f : {"uwbd.db", "uwbd.db-wal", "uwbd.db-shm"}) {
    fs::remove(fs::path(to_dir) / f);
    if (fs::exists(fs::path(from_dir) / f)) fs::copy_file(fs::path(from_dir) / f, fs::path(to_dir) / f);
  }
}

TEST(GatewaySecurity, NoDownlinkKeyNonceRepeatsAcrossRestartsWhateverTheDatabase) {
  GatewayRig rig("uwbd-sec");
  const std::string db = rig.options.state_dir + "/uwbd.db";
  const std::string backup = rig.options.state_dir + "/backup";
  TestBoard tag(kTag, 3, rig.key.public_key, 0);
  uint16_t port = 0;
  std::map<std::string, int> seen;  // hex(key) + counter -> times
  size_t downlinks = 0;
  // One gateway run: the board (re-)establishes a session, receives Welcome + ConfigPush (plus its
  // retransmission) and a command; every downlink nonce is recorded.
  auto run = [&](const std::string& what, const std::function<void()>& before) {
    SCOPED_TRACE(what);
    before();
    MetricsRegistry metrics;
    PositionHub hub(&metrics);
    rig.options.udp_port = port;
    Gateway g(rig.options, rig.key, &metrics, &hub);
    const Status started = g.Start();
    ASSERT_TRUE(started.ok()) << started.ToString();
    port = g.udp_port();
    TestBoard board(kTag, 3, rig.key.public_key, port);  // same board, same key pair, new boot
    v1::DownlinkMessage m;
    ASSERT_TRUE(board.Send(board.HelloFrame(v1::ROLE_TAG)));
    ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 3000));
    ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kConfigPush, &m, 3000));
    ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kConfigPush, &m, 3000));  // retransmitted
    ASSERT_TRUE(board.Send(board.SealedFrame(AckOf(m.config_push().revision()))));
    ASSERT_TRUE(Wait(g.SendCommand(kTag, BoardCommand::kIdentify, 100)).ok());
    ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kCommand, &m, 2000));
    for (const auto& [key, counter] : board.downlink_nonces()) {
      std::string k(reinterpret_cast<const char*>(key.data()), key.size());
      ++seen[k + ":" + std::to_string(counter)];
      ++downlinks;
    }
    g.Stop();
  };
  run("first start", [] {});
  CopyDb(rig.options.state_dir, backup);
  run("plain restart", [] {});
  run("gateway.* settings rows deleted", [&] { RawSql(db, "DELETE FROM settings WHERE key LIKE 'gateway.%'"); });
  run("epoch row corrupt", [&] {
    RawSql(db, "INSERT OR REPLACE INTO settings VALUES('gateway.downlink_epoch','not a number',0,'test')");
  });
  run("epoch row at the 32-bit maximum", [&] {
    RawSql(db, "INSERT OR REPLACE INTO settings VALUES('gateway.downlink_epoch','4294967295',0,'test')");
  });
  run("backup restored", [&] { CopyDb(backup, rig.options.state_dir); });
  run("same backup restored again", [&] { CopyDb(backup, rig.options.state_dir); });
  run("zero-byte database", [&] {
    for (const char* f : {"/uwbd.db-wal", "/uwbd.db-shm"}) std::filesystem::remove(rig.options.state_dir + f);
    std::filesystem::resize_file(db, 0);
  });
  EXPECT_GE(downlinks, 8u * 4u);
  for (const auto& [nonce, times] : seen) EXPECT_EQ(times, 1) << "a downlink (key, counter) pair was used twice";
  std::printf("%zu downlink frames over 8 gateway runs, %zu distinct (key, nonce) pairs\n", downlinks, seen.size());
}

}  // namespace
}  // namespace uwb::testing
