#include "daemon/api/token_auth.h"

#include <gtest/gtest.h>
#include <sodium.h>

namespace uwb {
namespace {

class TokenAuthTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_GE(sodium_init(), 0); }
};

TEST_F(TokenAuthTest, GeneratedTokenVerifiesWithItsRoleAndStoresOnlyAHash) {
  NewToken t = GenerateToken("ci", ApiRole::kOperator, "test", 1234);
  EXPECT_EQ(t.record.role, "operator");
  EXPECT_EQ(t.record.created_at_ms, 1234);
  EXPECT_EQ(TokenId(t.secret), t.record.id);
  EXPECT_EQ(t.record.secret_hash, HashToken(t.secret));
  const std::string hash(t.record.secret_hash.begin(), t.record.secret_hash.end());
  EXPECT_EQ(hash.find(t.secret.substr(17)), std::string::npos);
  TokenRegistry reg;
  reg.Add(t.record);
  auto id = reg.Verify(t.secret);
  ASSERT_TRUE(id.has_value());
  EXPECT_EQ(id->role, ApiRole::kOperator);
  EXPECT_EQ(id->name, "ci");
}

TEST_F(TokenAuthTest, WrongSecretUnknownIdMalformedAndRevokedAreRejected) {
  NewToken t = GenerateToken("a", ApiRole::kAdmin, "test", 0);
  TokenRegistry reg;
  reg.Load({t.record});
  std::string wrong = t.secret;
  wrong.back() = wrong.back() == '0' ? '1' : '0';
  EXPECT_FALSE(reg.Verify(wrong).has_value());
  NewToken other = GenerateToken("b", ApiRole::kAdmin, "test", 0);
  EXPECT_FALSE(reg.Verify(other.secret).has_value());
  EXPECT_FALSE(reg.Verify("").has_value());
  EXPECT_FALSE(reg.Verify("uwb_" + t.record.id).has_value());
  EXPECT_FALSE(reg.Verify(t.secret + "0").has_value());
  EXPECT_TRUE(reg.Verify(t.secret).has_value());
  reg.Remove(t.record.id);
  EXPECT_FALSE(reg.Verify(t.secret).has_value());
  EXPECT_EQ(reg.size(), 0u);
}

TEST_F(TokenAuthTest, TokensAreDistinct) {
  NewToken a = GenerateToken("a", ApiRole::kViewer, "t", 0);
  NewToken b = GenerateToken("a", ApiRole::kViewer, "t", 0);
  EXPECT_NE(a.secret, b.secret);
  EXPECT_NE(a.record.id, b.record.id);
}

TEST(BearerToken, ParsesTheSchemeCaseInsensitively) {
  EXPECT_EQ(BearerToken("Bearer abc"), "abc");
  EXPECT_EQ(BearerToken("bearer  abc "), "abc");
  EXPECT_EQ(BearerToken("Basic abc"), "");
  EXPECT_EQ(BearerToken("Bearer "), "");
  EXPECT_EQ(BearerToken("abc"), "");
}

TEST(ApiRole, NamesRoundTrip) {
  for (ApiRole r : {ApiRole::kViewer, ApiRole::kOperator, ApiRole::kAdmin}) {
    EXPECT_EQ(ParseApiRole(ApiRoleName(r)), r);
  }
  EXPECT_FALSE(ParseApiRole("root").has_value());
}

}  // namespace
}  // namespace uwb
