#include "core/protocol/handshake.h"

#include <gtest/gtest.h>

#include "core/protocol/frame_codec.h"
#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

KeyPair Pair(uint8_t seed_byte) {
  KeySeed seed{};
  seed.fill(seed_byte);
  KeyPair p;
  EXPECT_TRUE(KeyPairFromSeed(seed, &p).ok());
  return p;
}

HandshakeNonces Nonces(uint8_t b, uint8_t g) {
  HandshakeNonces n;
  n.board.fill(b);
  n.gateway.fill(g);
  return n;
}

class HandshakeTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(ProtocolInit().ok()); }
  KeyPair board_ = Pair(0x11);
  KeyPair gateway_ = Pair(0x22);
};

TEST_F(HandshakeTest, BothEndsDeriveTheSameKeys) {
  SessionKeys b, g;
  ASSERT_TRUE(BoardHandshakeKeys(board_, gateway_.public_key, Nonces(1, 2), &b).ok());
  ASSERT_TRUE(GatewayHandshakeKeys(gateway_, board_.public_key, Nonces(1, 2), &g).ok());
  EXPECT_EQ(b.tx, g.rx);
  EXPECT_EQ(b.rx, g.tx);
  EXPECT_NE(b.tx, b.rx);
}

TEST_F(HandshakeTest, KeysDifferFromTheStaticKeysAndForEveryNonce) {
  SessionKeys fixed;
  ASSERT_TRUE(BoardSessionKeys(board_, gateway_.public_key, &fixed).ok());
  SessionKeys a, b, c;
  ASSERT_TRUE(BoardHandshakeKeys(board_, gateway_.public_key, Nonces(1, 2), &a).ok());
  ASSERT_TRUE(BoardHandshakeKeys(board_, gateway_.public_key, Nonces(1, 3), &b).ok());
  ASSERT_TRUE(BoardHandshakeKeys(board_, gateway_.public_key, Nonces(4, 2), &c).ok());
  EXPECT_NE(a.tx, fixed.tx);
  EXPECT_NE(a.rx, fixed.rx);
  EXPECT_NE(a.tx, b.tx) << "a new gateway nonce must give new keys";
  EXPECT_NE(a.rx, b.rx);
  EXPECT_NE(a.tx, c.tx) << "a new board nonce must give new keys";
  // The nonces are not interchangeable (board nonce first, then gateway nonce).
  SessionKeys swapped;
  ASSERT_TRUE(BoardHandshakeKeys(board_, gateway_.public_key, Nonces(2, 1), &swapped).ok());
  EXPECT_NE(a.tx, swapped.tx);
}

TEST_F(HandshakeTest, AnotherKeyPairCannotDeriveTheKeys) {
  // An impostor that replays the board's Hello (public key included) but holds another secret key
  // gets other keys, so its proof does not open at the gateway.
  KeyPair impostor = Pair(0x33);
  impostor.public_key = board_.public_key;
  SessionKeys real, fake;
  ASSERT_TRUE(GatewayHandshakeKeys(gateway_, board_.public_key, Nonces(5, 6), &real).ok());
  ASSERT_TRUE(BoardHandshakeKeys(impostor, gateway_.public_key, Nonces(5, 6), &fake).ok());
  FrameSealer tx(Direction::kUplink, 7, fake.tx, 1);
  std::array<uint8_t, 64> frame{};
  const std::array<uint8_t, 3> payload = {1, 2, 3};
  const Result<size_t> n = tx.Seal(payload, frame);
  ASSERT_TRUE(n.ok());
  FrameOpener rx(Direction::kUplink);
  rx.SetSession(7, real.rx);
  std::array<uint8_t, 64> out{};
  EXPECT_EQ(rx.Open(std::span<const uint8_t>(frame.data(), n.value()), out).reason, RejectReason::kAuthFailed);
}

TEST_F(HandshakeTest, LowOrderPeerKeyIsRefused) {
  PublicKey zero{};
  SessionKeys k;
  EXPECT_EQ(BoardHandshakeKeys(board_, zero, Nonces(1, 2), &k).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(GatewayHandshakeKeys(gateway_, zero, Nonces(1, 2), &k).code(), StatusCode::kInvalidArgument);
}

TEST_F(HandshakeTest, RandomNoncesAreNotRepeatedOrZero) {
  HandshakeNonce a, b;
  ASSERT_TRUE(RandomNonce(&a).ok());
  ASSERT_TRUE(RandomNonce(&b).ok());
  EXPECT_FALSE(NoncesEqual(a, b));
  EXPECT_FALSE(NoncesEqual(a, HandshakeNonce{}));
  EXPECT_TRUE(NoncesEqual(a, a));
}

TEST(AnswerAllowed, NeverLargerThanTheCause) {
  EXPECT_TRUE(AnswerAllowed(60, 60));
  EXPECT_TRUE(AnswerAllowed(59, 60));
  EXPECT_FALSE(AnswerAllowed(61, 60));
}

}  // namespace
}  // namespace uwb
