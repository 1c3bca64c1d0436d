#include "daemon/app/state_dir.h"

#include <gtest/gtest.h>
#include <sodium.h>
#include <sys/stat.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/support/status_util.h"

namespace uwb {
namespace {

using testing::OkOr;

class StateDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/uwbd_state_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    root_ = tmpl;
  }
  void TearDown() override { std::filesystem::remove_all(root_); }
  static std::string Read(const std::string& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  static unsigned Mode(const std::string& p) {
    struct stat st {};
    EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
    return st.st_mode & 0777;
  }
  std::string root_;
};

TEST_F(StateDirTest, CreatesDirectory0700WithParents) {
  const std::string dir = root_ + "/a/b/state";
  std::string error, warning;
  ASSERT_TRUE(OkOr(EnsureStateDir(dir, &warning), &error)) << error;
  EXPECT_EQ(Mode(dir), 0700u);
  EXPECT_TRUE(warning.empty());
  ASSERT_TRUE(OkOr(EnsureStateDir(dir, &warning), &error)) << error;  // existing: fine
  ::chmod(dir.c_str(), 0755);
  ASSERT_TRUE(OkOr(EnsureStateDir(dir, &warning), &error));
  EXPECT_NE(warning.find("mode 755"), std::string::npos) << warning;
  std::ofstream(root_ + "/file") << "x";
  EXPECT_FALSE(OkOr(EnsureStateDir(root_ + "/file", &warning), &error));
  EXPECT_NE(error.find("not a directory"), std::string::npos);
}

TEST_F(StateDirTest, CreatesKeyPairOnceAndKeepsIt) {
  KeyPair first, second;
  GatewayKeyOutcome outcome;
  std::string error;
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, {}, &first, &outcome), &error)) << error;
  EXPECT_TRUE(outcome.created);
  EXPECT_TRUE(outcome.warnings.empty());
  EXPECT_EQ(Mode(root_ + "/gateway.key"), 0600u);
  const std::string pub = Read(root_ + "/gateway.pub");
  EXPECT_EQ(pub, HexEncode(first.public_key.data(), 32) + "\n");
  EXPECT_EQ(pub.size(), 65u);
  // The public key belongs to the secret key.
  PublicKey derived{};
  ASSERT_EQ(crypto_scalarmult_base(derived.data(), first.secret_key.data()), 0);
  EXPECT_EQ(derived, first.public_key);

  std::filesystem::remove(root_ + "/gateway.pub");
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, {}, &second, &outcome), &error)) << error;
  EXPECT_FALSE(outcome.created);
  EXPECT_TRUE(outcome.warnings.empty());
  EXPECT_EQ(second.secret_key, first.secret_key);
  EXPECT_EQ(second.public_key, first.public_key);
  EXPECT_EQ(Read(root_ + "/gateway.pub"), pub);  // rewritten
  EXPECT_FALSE(std::filesystem::exists(root_ + "/gateway.key.tmp"));
}

TEST_F(StateDirTest, MalformedKeyIsAnErrorAndNotOverwritten) {
  std::ofstream(root_ + "/gateway.key") << "not hex\n";
  KeyPair key;
  GatewayKeyOutcome outcome;
  std::string error;
  EXPECT_FALSE(OkOr(LoadOrCreateGatewayKey(root_, {}, &key, &outcome), &error));
  EXPECT_NE(error.find("malformed"), std::string::npos) << error;
  EXPECT_EQ(Read(root_ + "/gateway.key"), "not hex\n");
}

// Approved boards only talk to the gateway whose public key they hold: a silently made new key
// locks every one of them out.
TEST_F(StateDirTest, MissingKeyWithApprovedBoardsIsRefusedUnlessANewKeyIsAsked) {
  KeyPair key;
  GatewayKeyOutcome outcome;
  std::string error;
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, {}, &key, &outcome), &error)) << error;
  const std::string pub = Read(root_ + "/gateway.pub");
  std::filesystem::remove(root_ + "/gateway.key");

  int calls = 0;
  GatewayKeyPolicy policy;
  policy.count_approved_boards = [&calls]() -> Result<int64_t> {
    ++calls;
    return int64_t{3};
  };
  EXPECT_FALSE(OkOr(LoadOrCreateGatewayKey(root_, policy, &key, &outcome), &error));
  EXPECT_EQ(calls, 1);
  EXPECT_NE(error.find(root_ + "/gateway.key is missing"), std::string::npos) << error;
  EXPECT_NE(error.find("3 approved boards"), std::string::npos) << error;
  EXPECT_NE(error.find("Restore " + root_ + "/gateway.key from a backup"), std::string::npos) << error;
  EXPECT_NE(error.find(pub.substr(0, 64)), std::string::npos) << error;  // which key to look for
  EXPECT_NE(error.find("--new-gateway-key"), std::string::npos) << error;
  EXPECT_FALSE(std::filesystem::exists(root_ + "/gateway.key"));
  EXPECT_EQ(Read(root_ + "/gateway.pub"), pub);

  // The database cannot be read: nothing is created either.
  GatewayKeyPolicy unreadable;
  unreadable.count_approved_boards = []() -> Result<int64_t> {
    return Status(StatusCode::kDataLoss, "corrupt");
  };
  EXPECT_FALSE(OkOr(LoadOrCreateGatewayKey(root_, unreadable, &key, &outcome), &error));
  EXPECT_NE(error.find("data_loss: corrupt"), std::string::npos) << error;
  EXPECT_FALSE(std::filesystem::exists(root_ + "/gateway.key"));

  policy.allow_new_key = true;
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, policy, &key, &outcome), &error)) << error;
  EXPECT_TRUE(outcome.created);
  ASSERT_EQ(outcome.warnings.size(), 1u);
  EXPECT_NE(outcome.warnings[0].find("3 approved boards"), std::string::npos) << outcome.warnings[0];
  EXPECT_NE(outcome.warnings[0].find("re-provisioned"), std::string::npos) << outcome.warnings[0];
  EXPECT_EQ(Mode(root_ + "/gateway.key"), 0600u);
  EXPECT_NE(Read(root_ + "/gateway.pub"), pub);

  // With the key present the database is not asked.
  calls = 0;
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, policy, &key, &outcome), &error)) << error;
  EXPECT_EQ(calls, 0);
  EXPECT_FALSE(outcome.created);
}

TEST_F(StateDirTest, MissingKeyWithoutApprovedBoardsIsCreated) {
  GatewayKeyPolicy policy;
  policy.count_approved_boards = []() -> Result<int64_t> { return int64_t{0}; };
  KeyPair key;
  GatewayKeyOutcome outcome;
  std::string error;
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, policy, &key, &outcome), &error)) << error;
  EXPECT_TRUE(outcome.created);
  EXPECT_TRUE(outcome.warnings.empty());
}

TEST_F(StateDirTest, KeyReadableByOthersGivesAWarning) {
  KeyPair key;
  GatewayKeyOutcome outcome;
  std::string error;
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, {}, &key, &outcome), &error)) << error;
  ASSERT_EQ(::chmod((root_ + "/gateway.key").c_str(), 0644), 0);
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, {}, &key, &outcome), &error)) << error;
  ASSERT_EQ(outcome.warnings.size(), 1u);
  EXPECT_NE(outcome.warnings[0].find("mode 644"), std::string::npos) << outcome.warnings[0];
  EXPECT_NE(outcome.warnings[0].find("chmod 0600 " + root_ + "/gateway.key"), std::string::npos);
  ASSERT_EQ(::chmod((root_ + "/gateway.key").c_str(), 0640), 0);
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, {}, &key, &outcome), &error)) << error;
  EXPECT_EQ(outcome.warnings.size(), 1u);  // group-readable too
  ASSERT_EQ(::chmod((root_ + "/gateway.key").c_str(), 0600), 0);
  ASSERT_TRUE(OkOr(LoadOrCreateGatewayKey(root_, {}, &key, &outcome), &error)) << error;
  EXPECT_TRUE(outcome.warnings.empty());
}

TEST(Hex, RoundTrip) {
  const uint8_t bytes[] = {0x00, 0xab, 0xff, 0x10};
  EXPECT_EQ(HexEncode(bytes, 4), "00abff10");
  uint8_t back[4] = {};
  EXPECT_TRUE(HexDecode("00ABff10", back, 4));
  EXPECT_EQ(std::memcmp(back, bytes, 4), 0);
  EXPECT_FALSE(HexDecode("00abff1", back, 4));
  EXPECT_FALSE(HexDecode("00abff1g", back, 4));
}

}  // namespace
}  // namespace uwb
