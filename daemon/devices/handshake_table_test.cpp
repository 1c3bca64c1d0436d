#include "daemon/devices/handshake_table.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/protocol/frame_codec.h"
#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

constexpr int64_t kS = 1'000'000'000;

class HandshakeTableTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ProtocolInit().ok());
    KeySeed s{};
    s.fill(1);
    ASSERT_TRUE(KeyPairFromSeed(s, &board_).ok());
    s.fill(2);
    ASSERT_TRUE(KeyPairFromSeed(s, &gateway_).ok());
  }
  // One handshake of `device` with gateway nonce byte `g`: adds the gateway's side to `t` and
  // returns the board's keys.
  SessionKeys Open(HandshakeTable& t, uint64_t device, uint8_t g, int64_t now) {
    HandshakeNonces n;
    n.board.fill(0xB0);
    n.gateway.fill(g);
    SessionKeys gk, bk;
    EXPECT_TRUE(GatewayHandshakeKeys(gateway_, board_.public_key, n, &gk).ok());
    EXPECT_TRUE(BoardHandshakeKeys(board_, gateway_.public_key, n, &bk).ok());
    t.Add(board_.public_key, device, n, gk, now);
    return bk;
  }
  static std::vector<uint8_t> Proof(uint64_t device, const SessionKeys& board_keys, uint64_t counter = 7) {
    FrameSealer tx(Direction::kUplink, device, board_keys.tx, counter);
    std::vector<uint8_t> out(128);
    const std::vector<uint8_t> payload = {0x0A, 0x00};
    out.resize(tx.Seal(payload, out).value());
    return out;
  }
  std::optional<PendingHandshake> Try(HandshakeTable& t, const std::vector<uint8_t>& d, int64_t now) {
    FrameHeader h;
    EXPECT_EQ(ParseFrameHeader(d, &h), HeaderError::kNone);
    size_t n = 0;
    return t.Prove(h, d, buf_, &n, now);
  }
  KeyPair board_, gateway_;
  std::array<uint8_t, 256> buf_{};
};

TEST_F(HandshakeTableTest, ProofOpensOnceAndOnlyWithTheHandshakesKeys) {
  HandshakeTable t;
  const SessionKeys bk = Open(t, 42, 0x01, 0);
  EXPECT_TRUE(t.Has(42, 0));
  EXPECT_FALSE(t.Has(43, 0));
  // A frame under other keys (e.g. the static keys, or a replay of an older session's frame) fails.
  SessionKeys fixed;
  ASSERT_TRUE(BoardSessionKeys(board_, gateway_.public_key, &fixed).ok());
  EXPECT_FALSE(Try(t, Proof(42, fixed), 1));
  const auto proof = Proof(42, bk);
  auto h = Try(t, proof, 1);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->device_id, 42u);
  EXPECT_EQ(h->board_public, board_.public_key);
  // One handshake, one session: the same proof again finds nothing.
  EXPECT_FALSE(Try(t, proof, 2));
  EXPECT_EQ(t.size(), 0u);
}

TEST_F(HandshakeTableTest, EntriesExpire) {
  HandshakeTable t(16, 4, 10 * kS);
  const SessionKeys bk = Open(t, 42, 0x01, 0);
  EXPECT_TRUE(t.Has(42, 10 * kS - 1));
  EXPECT_FALSE(t.Has(42, 10 * kS));
  EXPECT_FALSE(Try(t, Proof(42, bk), 10 * kS));
  t.Expire(10 * kS);
  EXPECT_EQ(t.size(), 0u);
}

TEST_F(HandshakeTableTest, PerDeviceLimitKeepsTheNewest) {
  HandshakeTable t(16, 2);
  const SessionKeys first = Open(t, 42, 0x01, 0);
  const SessionKeys second = Open(t, 42, 0x02, 0);
  const SessionKeys third = Open(t, 42, 0x03, 0);  // pushes out the first
  EXPECT_EQ(t.size(), 2u);
  EXPECT_FALSE(Try(t, Proof(42, first), 1));
  EXPECT_TRUE(Try(t, Proof(42, third), 1));
  EXPECT_TRUE(Try(t, Proof(42, second), 1));
}

TEST_F(HandshakeTableTest, CapacityEvictsTheOldestAcrossDevices) {
  HandshakeTable t(3, 4);
  const SessionKeys a = Open(t, 1, 0x01, 0);
  Open(t, 2, 0x02, 0);
  Open(t, 3, 0x03, 0);
  const SessionKeys d = Open(t, 4, 0x04, 0);
  EXPECT_EQ(t.size(), 3u);
  EXPECT_FALSE(Try(t, Proof(1, a), 1));
  EXPECT_TRUE(Try(t, Proof(4, d), 1));
  // Many adds and proofs keep the bookkeeping bounded.
  for (int i = 0; i < 1000; ++i) {
    const SessionKeys k = Open(t, 100 + uint64_t(i), uint8_t(i), 0);
    if (i % 2 == 0) {
      EXPECT_TRUE(Try(t, Proof(100 + uint64_t(i), k), 1));
    }
  }
  EXPECT_LE(t.size(), 3u);
}

TEST_F(HandshakeTableTest, WrongDeviceIdInTheHeaderFindsNothing) {
  HandshakeTable t;
  const SessionKeys bk = Open(t, 42, 0x01, 0);
  EXPECT_FALSE(Try(t, Proof(43, bk), 1));
  EXPECT_TRUE(t.Has(42, 1));
}

}  // namespace
}  // namespace uwb
