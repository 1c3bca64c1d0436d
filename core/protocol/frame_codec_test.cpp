#include "core/protocol/frame_codec.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

constexpr uint64_t kDevice = 0xB0A4D0000000002Aull;

KeySeed Seed(uint8_t b) {
  KeySeed s;
  s.fill(b);
  return s;
}

class FrameCodecTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ProtocolInit().ok());
    ASSERT_TRUE(KeyPairFromSeed(Seed(0x11), &board_).ok());
    ASSERT_TRUE(KeyPairFromSeed(Seed(0x22), &gateway_).ok());
    ASSERT_TRUE(BoardSessionKeys(board_, gateway_.public_key, &board_keys_).ok());
    ASSERT_TRUE(GatewaySessionKeys(gateway_, board_.public_key, &gateway_keys_).ok());
    gateway_rx_.SetSession(kDevice, gateway_keys_.rx);
  }

  std::vector<uint8_t> SealUp(FrameSealer& s, const std::vector<uint8_t>& payload) {
    std::vector<uint8_t> out(kMaxDatagramBytes);
    Result<size_t> n = s.Seal(payload, out);
    EXPECT_TRUE(n.ok()) << n.status().message();
    out.resize(n.ok() ? n.value() : 0);
    return out;
  }

  OpenedFrame OpenAtGateway(const std::vector<uint8_t>& d) { return gateway_rx_.Open(d, buf_); }

  static void ExpectCountsAddUp(const OpenerCounters& c) {
    EXPECT_EQ(c.received, c.accepted_sealed + c.accepted_hello + c.rejected_total());
  }

  KeyPair board_, gateway_;
  SessionKeys board_keys_, gateway_keys_;
  FrameOpener gateway_rx_{Direction::kUplink};
  std::array<uint8_t, kMaxDatagramBytes> buf_{};
};

TEST_F(FrameCodecTest, UplinkAndDownlinkRoundTrip) {
  FrameSealer board_tx(Direction::kUplink, kDevice, board_keys_.tx, 1);
  const std::vector<uint8_t> payload = {1, 2, 3, 4, 5};
  const auto d = SealUp(board_tx, payload);
  OpenedFrame f = OpenAtGateway(d);
  ASSERT_EQ(f.kind, OpenedFrame::Kind::kSealed) << RejectReasonName(f.reason);
  EXPECT_EQ(f.header.counter, 1u);
  EXPECT_EQ(f.header.device_id, kDevice);
  ASSERT_EQ(f.payload_size, payload.size());
  EXPECT_EQ(0, std::memcmp(buf_.data(), payload.data(), payload.size()));
  EXPECT_EQ(board_tx.next_counter(), 2u);

  FrameSealer gateway_tx(Direction::kDownlink, kDevice, gateway_keys_.tx, 1000);
  FrameOpener board_rx(Direction::kDownlink);
  board_rx.SetSession(kDevice, board_keys_.rx);
  std::vector<uint8_t> down(kMaxDatagramBytes);
  Result<size_t> n = gateway_tx.Seal(payload, down);
  ASSERT_TRUE(n.ok());
  down.resize(n.value());
  OpenedFrame g = board_rx.Open(down, buf_);
  ASSERT_EQ(g.kind, OpenedFrame::Kind::kSealed) << RejectReasonName(g.reason);
  EXPECT_EQ(g.header.direction(), Direction::kDownlink);
  // The uplink opener refuses the downlink frame; the board refuses its own uplink frames.
  EXPECT_EQ(OpenAtGateway(down).reason, RejectReason::kWrongDirection);
  EXPECT_EQ(board_rx.Open(d, buf_).reason, RejectReason::kWrongDirection);
}

TEST_F(FrameCodecTest, ReplayedAndReorderedFrames) {
  FrameSealer tx(Direction::kUplink, kDevice, board_keys_.tx, 100);
  std::vector<std::vector<uint8_t>> frames;
  for (int i = 0; i < 5; ++i) frames.push_back(SealUp(tx, {static_cast<uint8_t>(i)}));
  EXPECT_TRUE(OpenAtGateway(frames[4]).ok());
  EXPECT_TRUE(OpenAtGateway(frames[1]).ok());  // reordered, inside the window
  EXPECT_EQ(OpenAtGateway(frames[4]).reason, RejectReason::kReplayed);
  EXPECT_EQ(OpenAtGateway(frames[1]).reason, RejectReason::kReplayed);
  EXPECT_TRUE(OpenAtGateway(frames[0]).ok());
  EXPECT_EQ(gateway_rx_.counters().accepted_sealed, 3u);
  EXPECT_EQ(gateway_rx_.counters().of(RejectReason::kReplayed), 2u);
  ExpectCountsAddUp(gateway_rx_.counters());
}

TEST_F(FrameCodecTest, ForgedFrameDoesNotMoveReplayWindow) {
  FrameSealer tx(Direction::kUplink, kDevice, board_keys_.tx, 10);
  auto good = SealUp(tx, {9, 9, 9});
  // An attacker's frame with a huge counter and a garbage tag.
  SessionKey wrong{};
  FrameSealer evil(Direction::kUplink, kDevice, wrong, UINT64_MAX - 1);
  auto forged = SealUp(evil, {1});
  EXPECT_EQ(OpenAtGateway(forged).reason, RejectReason::kAuthFailed);
  EXPECT_TRUE(OpenAtGateway(good).ok());
  EXPECT_EQ(gateway_rx_.replay_window().highest(), 10u);
}

TEST_F(FrameCodecTest, HelloIsTheOnlyUnsealedFrame) {
  FrameOpener intake(Direction::kUplink);  // no session: a gateway's enrollment intake
  FrameSealer tx(Direction::kUplink, kDevice, board_keys_.tx, 1);
  std::vector<uint8_t> out(kMaxDatagramBytes);
  const std::vector<uint8_t> hello_payload = {0x0A, 0x02, 0x08, 0x01};
  Result<size_t> n = tx.Hello(hello_payload, out);
  ASSERT_TRUE(n.ok());
  out.resize(n.value());
  EXPECT_EQ(out.size(), kFrameHeaderBytes + hello_payload.size());
  EXPECT_EQ(out[3], kFlagHello);

  OpenedFrame f = intake.Open(out, buf_);
  ASSERT_EQ(f.kind, OpenedFrame::Kind::kHello);
  EXPECT_EQ(f.payload_size, hello_payload.size());
  EXPECT_EQ(0, std::memcmp(buf_.data(), hello_payload.data(), hello_payload.size()));
  EXPECT_TRUE(intake.replay_window().empty()) << "unauthenticated Hello moved the window";
  EXPECT_EQ(OpenAtGateway(out).kind, OpenedFrame::Kind::kHello);  // also with a session
  EXPECT_TRUE(gateway_rx_.replay_window().empty());

  // Sealed frames need a session.
  auto sealed = SealUp(tx, {1});
  EXPECT_EQ(intake.Open(sealed, buf_).reason, RejectReason::kNoSession);

  // Unsealed without the hello flag is refused; a hello flag on a downlink frame is a Challenge,
  // and a board's opener says so (it is as unauthenticated as a Hello).
  auto plain = out;
  plain[3] = 0;
  EXPECT_EQ(intake.Open(plain, buf_).reason, RejectReason::kUnsealedNotHello);
  FrameOpener board_rx(Direction::kDownlink);
  auto down_hello = out;
  down_hello[3] = kFlagHello | kFlagDownlink;
  EXPECT_EQ(board_rx.Open(down_hello, buf_).kind, OpenedFrame::Kind::kChallenge);
  EXPECT_TRUE(board_rx.replay_window().empty());
  EXPECT_EQ(intake.Open(down_hello, buf_).reason, RejectReason::kWrongDirection);

  // EncodeChallengeFrame writes exactly that: header with counter 0, then the payload in clear.
  std::vector<uint8_t> challenge(kMaxDatagramBytes);
  Result<size_t> c = EncodeChallengeFrame(kDevice, hello_payload, challenge);
  ASSERT_TRUE(c.ok());
  challenge.resize(c.value());
  EXPECT_EQ(challenge[3], kFlagHello | kFlagDownlink);
  OpenedFrame cf = board_rx.Open(challenge, buf_);
  ASSERT_EQ(cf.kind, OpenedFrame::Kind::kChallenge);
  EXPECT_EQ(cf.header.device_id, kDevice);
  EXPECT_EQ(cf.header.counter, 0u);
  EXPECT_EQ(cf.payload_size, hello_payload.size());
  std::vector<uint8_t> small(kFrameHeaderBytes);
  EXPECT_EQ(EncodeChallengeFrame(kDevice, hello_payload, small).status().code(), StatusCode::kResourceExhausted);

  // A downlink sealer cannot produce a Hello.
  FrameSealer gw(Direction::kDownlink, kDevice, gateway_keys_.tx, 1);
  EXPECT_EQ(gw.Hello(hello_payload, out).status().code(), StatusCode::kFailedPrecondition);
}

TEST_F(FrameCodecTest, EveryRejectReasonIsCounted) {
  FrameSealer tx(Direction::kUplink, kDevice, board_keys_.tx, 50);
  const auto good = SealUp(tx, {1, 2, 3});

  EXPECT_EQ(OpenAtGateway(std::vector<uint8_t>(kMaxDatagramBytes + 1)).reason,
            RejectReason::kTooLarge);
  EXPECT_EQ(OpenAtGateway(std::vector<uint8_t>(good.begin(), good.begin() + 19)).reason,
            RejectReason::kTruncated);
  EXPECT_EQ(OpenAtGateway(std::vector<uint8_t>(good.begin(), good.begin() + 35)).reason,
            RejectReason::kTruncated);
  auto bad = good;
  bad[0] = 'X';
  EXPECT_EQ(OpenAtGateway(bad).reason, RejectReason::kBadMagic);
  bad = good;
  bad[2] = 1;  // protocol version 1 (static session keys) is no longer spoken
  EXPECT_EQ(OpenAtGateway(bad).reason, RejectReason::kBadVersion);
  bad = good;
  bad[3] |= 0x80;
  EXPECT_EQ(OpenAtGateway(bad).reason, RejectReason::kBadFlags);
  bad = good;
  bad[3] |= kFlagHello;
  EXPECT_EQ(OpenAtGateway(bad).reason, RejectReason::kBadFlags);
  bad = good;
  bad[3] |= kFlagDownlink;
  EXPECT_EQ(OpenAtGateway(bad).reason, RejectReason::kWrongDirection);
  bad = good;
  bad[4] ^= 1;
  EXPECT_EQ(OpenAtGateway(bad).reason, RejectReason::kWrongDevice);
  bad = good;
  bad[3] = 0;
  EXPECT_EQ(OpenAtGateway(bad).reason, RejectReason::kUnsealedNotHello);
  bad = good;
  bad.back() ^= 1;
  EXPECT_EQ(OpenAtGateway(bad).reason, RejectReason::kAuthFailed);
  std::array<uint8_t, 2> tiny{};
  EXPECT_EQ(gateway_rx_.Open(good, tiny).reason, RejectReason::kTooLarge);
  EXPECT_TRUE(OpenAtGateway(good).ok());
  EXPECT_EQ(OpenAtGateway(good).reason, RejectReason::kReplayed);
  FrameOpener no_session(Direction::kUplink);
  EXPECT_EQ(no_session.Open(good, buf_).reason, RejectReason::kNoSession);

  const OpenerCounters& c = gateway_rx_.counters();
  for (size_t r = 0; r < static_cast<size_t>(RejectReason::kCount); ++r) {
    const auto reason = static_cast<RejectReason>(r);
    if (reason == RejectReason::kNoSession) continue;
    EXPECT_GE(c.of(reason), 1u) << RejectReasonName(reason);
  }
  EXPECT_EQ(c.of(RejectReason::kTruncated), 2u);
  EXPECT_EQ(c.of(RejectReason::kBadFlags), 2u);
  EXPECT_EQ(c.of(RejectReason::kTooLarge), 2u);
  EXPECT_EQ(c.accepted_sealed, 1u);
  ExpectCountsAddUp(c);
}

TEST_F(FrameCodecTest, ReasonNamesAreDistinct) {
  for (size_t a = 0; a < static_cast<size_t>(RejectReason::kCount); ++a) {
    EXPECT_STRNE(RejectReasonName(static_cast<RejectReason>(a)), "unknown");
    for (size_t b = a + 1; b < static_cast<size_t>(RejectReason::kCount); ++b) {
      EXPECT_STRNE(RejectReasonName(static_cast<RejectReason>(a)),
                   RejectReasonName(static_cast<RejectReason>(b)));
    }
  }
}

TEST_F(FrameCodecTest, SealerLimits) {
  FrameSealer tx(Direction::kUplink, kDevice, board_keys_.tx, 1);
  std::vector<uint8_t> out(kMaxDatagramBytes + 64);
  std::vector<uint8_t> big(kMaxSealedPayloadBytes + 1);
  EXPECT_EQ(tx.Seal(big, out).status().code(), StatusCode::kOutOfRange);
  big.pop_back();
  Result<size_t> n = tx.Seal(big, out);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n.value(), kMaxDatagramBytes);
  std::vector<uint8_t> small(10);
  EXPECT_EQ(tx.Seal({}, small).status().code(), StatusCode::kResourceExhausted);
  EXPECT_EQ(tx.next_counter(), 2u) << "counter advanced on failure";
  FrameSealer zero(Direction::kUplink, kDevice, board_keys_.tx, 0);
  EXPECT_EQ(zero.Seal({}, out).status().code(), StatusCode::kResourceExhausted);
  FrameSealer last(Direction::kUplink, kDevice, board_keys_.tx, UINT64_MAX - 1);
  EXPECT_TRUE(last.Seal({}, out).ok());
  EXPECT_EQ(last.Seal({}, out).status().code(), StatusCode::kResourceExhausted);
}

TEST_F(FrameCodecTest, SessionChangeResetsOrKeepsReplayState) {
  FrameSealer tx(Direction::kUplink, kDevice, board_keys_.tx, 7);
  auto f = SealUp(tx, {1});
  EXPECT_TRUE(OpenAtGateway(f).ok());
  gateway_rx_.SetSession(kDevice, gateway_keys_.rx, /*keep_replay_state=*/true);
  EXPECT_EQ(OpenAtGateway(f).reason, RejectReason::kReplayed);
  gateway_rx_.SetSession(kDevice, gateway_keys_.rx);
  EXPECT_TRUE(OpenAtGateway(f).ok());
  gateway_rx_.ClearSession();
  EXPECT_FALSE(gateway_rx_.has_session());
  EXPECT_EQ(OpenAtGateway(f).reason, RejectReason::kNoSession);
}

// 100k random and mutated datagrams: the opener never crashes, never accepts a forgery, and every
// datagram is counted exactly once.
TEST_F(FrameCodecTest, FuzzRandomAndMutatedFrames) {
  std::mt19937_64 rng(0xC0FFEE);
  FrameSealer tx(Direction::kUplink, kDevice, board_keys_.tx, 1);
  std::vector<std::vector<uint8_t>> seeds;
  for (int i = 0; i < 32; ++i) {
    std::vector<uint8_t> p(rng() % 200);
    for (auto& b : p) b = static_cast<uint8_t>(rng());
    seeds.push_back(SealUp(tx, p));
  }
  const std::vector<uint8_t> hello_payload = {0x0A, 0x00};
  std::vector<uint8_t> hello(kMaxDatagramBytes);
  hello.resize(tx.Hello(hello_payload, hello).value());
  seeds.push_back(hello);

  constexpr int kIterations = 100000;
  for (int i = 0; i < kIterations; ++i) {
    std::vector<uint8_t> d;
    const int mode = static_cast<int>(rng() % 4);
    if (mode == 0) {  // pure noise, sometimes with a valid-looking start
      d.resize(rng() % (kMaxDatagramBytes + 40));
      for (auto& b : d) b = static_cast<uint8_t>(rng());
      if (d.size() >= 4 && (rng() & 1)) {
        d[0] = kFrameMagic0;
        d[1] = kFrameMagic1;
        d[2] = kProtocolVersion;
        d[3] = static_cast<uint8_t>(rng() & 0x07);
      }
    } else {  // mutate a genuine frame: flips, truncation, extension
      const std::vector<uint8_t>& seed = seeds[rng() % seeds.size()];
      d = seed;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int k = 0; k < flips; ++k) d[rng() % d.size()] ^= static_cast<uint8_t>(1 + rng() % 255);
      if (d == seed) d[rng() % d.size()] ^= 0x01;  // two flips cancelled out
      if (mode == 2) d.resize(rng() % (d.size() + 1));
      if (mode == 3) d.insert(d.end(), rng() % 8, static_cast<uint8_t>(rng()));
    }
    // Usually a full-size payload buffer, sometimes one that is too small.
    std::vector<uint8_t> out((rng() & 7) == 0 ? rng() % 64 : kMaxDatagramBytes);
    OpenedFrame f = gateway_rx_.Open(d, out);
    ASSERT_LE(f.payload_size, out.size());
  }
  const OpenerCounters& c = gateway_rx_.counters();
  EXPECT_EQ(c.received, static_cast<uint64_t>(kIterations));
  ExpectCountsAddUp(c);
  // Every mutation changes at least one byte, so no sealed frame may open.
  EXPECT_EQ(c.accepted_sealed, 0u);
  EXPECT_GT(c.of(RejectReason::kAuthFailed), 1000u);
  EXPECT_GT(c.of(RejectReason::kBadMagic), 1000u);
  EXPECT_GT(c.of(RejectReason::kTruncated), 100u);

  // The genuine frames still open afterwards: the forgeries did not disturb the session.
  for (size_t i = 0; i + 1 < seeds.size(); ++i) {
    EXPECT_TRUE(OpenAtGateway(seeds[i]).ok()) << i;
  }
}

}  // namespace
}  // namespace uwb
