#include "core/protocol/session_keys.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

KeySeed Seed(uint8_t b) {
  KeySeed s;
  s.fill(b);
  return s;
}

class SessionKeysTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(ProtocolInit().ok()); }
};

TEST_F(SessionKeysTest, ProtocolInitIsIdempotent) {
  EXPECT_TRUE(ProtocolInit().ok());
  EXPECT_TRUE(ProtocolInit().ok());
}

TEST_F(SessionKeysTest, BoardTxIsGatewayRxAndViceVersa) {
  KeyPair board, gateway;
  ASSERT_TRUE(GenerateKeyPair(&board).ok());
  ASSERT_TRUE(GenerateKeyPair(&gateway).ok());
  SessionKeys b, g;
  ASSERT_TRUE(BoardSessionKeys(board, gateway.public_key, &b).ok());
  ASSERT_TRUE(GatewaySessionKeys(gateway, board.public_key, &g).ok());
  EXPECT_EQ(b.tx, g.rx);
  EXPECT_EQ(b.rx, g.tx);
  EXPECT_NE(b.tx, b.rx);
}

TEST_F(SessionKeysTest, DifferentBoardsGetDifferentKeys) {
  KeyPair a, b, gateway;
  ASSERT_TRUE(KeyPairFromSeed(Seed(1), &a).ok());
  ASSERT_TRUE(KeyPairFromSeed(Seed(2), &b).ok());
  ASSERT_TRUE(KeyPairFromSeed(Seed(3), &gateway).ok());
  SessionKeys ka, kb;
  ASSERT_TRUE(BoardSessionKeys(a, gateway.public_key, &ka).ok());
  ASSERT_TRUE(BoardSessionKeys(b, gateway.public_key, &kb).ok());
  EXPECT_NE(ka.tx, kb.tx);
  EXPECT_NE(ka.rx, kb.rx);
}

TEST_F(SessionKeysTest, SeedIsDeterministicAndGenerateIsRandom) {
  KeyPair a, b;
  ASSERT_TRUE(KeyPairFromSeed(Seed(9), &a).ok());
  ASSERT_TRUE(KeyPairFromSeed(Seed(9), &b).ok());
  EXPECT_EQ(a.public_key, b.public_key);
  EXPECT_EQ(a.secret_key, b.secret_key);
  KeyPair r1, r2;
  ASSERT_TRUE(GenerateKeyPair(&r1).ok());
  ASSERT_TRUE(GenerateKeyPair(&r2).ok());
  EXPECT_NE(r1.public_key, r2.public_key);
}

TEST_F(SessionKeysTest, RejectsLowOrderPeerKey) {
  KeyPair board;
  ASSERT_TRUE(KeyPairFromSeed(Seed(4), &board).ok());
  PublicKey zero{};  // the identity point: the shared secret would be all zeros
  SessionKeys k;
  EXPECT_EQ(BoardSessionKeys(board, zero, &k).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(GatewaySessionKeys(board, zero, &k).code(), StatusCode::kInvalidArgument);
}

TEST_F(SessionKeysTest, FingerprintIsSixteenHexDigitsAndDistinguishesKeys) {
  KeyPair a, b;
  ASSERT_TRUE(KeyPairFromSeed(Seed(5), &a).ok());
  ASSERT_TRUE(KeyPairFromSeed(Seed(6), &b).ok());
  const KeyFingerprint fa = FingerprintOf(a.public_key);
  const KeyFingerprint fb = FingerprintOf(b.public_key);
  EXPECT_EQ(std::strlen(fa.data()), 16u);
  for (size_t i = 0; i < 16; ++i) {
    EXPECT_TRUE((fa[i] >= '0' && fa[i] <= '9') || (fa[i] >= 'a' && fa[i] <= 'f')) << fa.data();
  }
  EXPECT_EQ(std::string(fa.data()), std::string(FingerprintOf(a.public_key).data()));
  EXPECT_NE(std::string(fa.data()), std::string(fb.data()));
}

TEST_F(SessionKeysTest, FingerprintOfAllZeroKeyIsBlake2bPrefix) {
  // Independent value: hashlib.blake2b(bytes(32), digest_size=32).hexdigest()[:16] in Python.
  PublicKey zero{};
  EXPECT_STREQ(FingerprintOf(zero).data(), "89eb0d6a8a691dae");
}

TEST_F(SessionKeysTest, WipeKeyZeroes) {
  SessionKey k;
  k.fill(0xAB);
  WipeKey(&k);
  EXPECT_EQ(k, SessionKey{});
}

}  // namespace
}  // namespace uwb
