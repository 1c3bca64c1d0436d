#include "daemon/app/state_dir.h"

#include <gtest/gtest.h>
#include <sodium.h>
#include <sys/stat.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace uwb {
namespace {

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
  ASSERT_TRUE(EnsureStateDir(dir, &error, &warning)) << error;
  EXPECT_EQ(Mode(dir), 0700u);
  EXPECT_TRUE(warning.empty());
  ASSERT_TRUE(EnsureStateDir(dir, &error, &warning)) << error;  // existing: fine
  ::chmod(dir.c_str(), 0755);
  ASSERT_TRUE(EnsureStateDir(dir, &error, &warning));
  EXPECT_NE(warning.find("mode 755"), std::string::npos) << warning;
  std::ofstream(root_ + "/file") << "x";
  EXPECT_FALSE(EnsureStateDir(root_ + "/file", &error, &warning));
  EXPECT_NE(error.find("not a directory"), std::string::npos);
}

TEST_F(StateDirTest, CreatesKeyPairOnceAndKeepsIt) {
  KeyPair first, second;
  bool created = false;
  std::string error;
  ASSERT_TRUE(LoadOrCreateGatewayKey(root_, &first, &created, &error)) << error;
  EXPECT_TRUE(created);
  EXPECT_EQ(Mode(root_ + "/gateway.key"), 0600u);
  const std::string pub = Read(root_ + "/gateway.pub");
  EXPECT_EQ(pub, HexEncode(first.public_key.data(), 32) + "\n");
  EXPECT_EQ(pub.size(), 65u);
  // The public key belongs to the secret key.
  PublicKey derived{};
  ASSERT_EQ(crypto_scalarmult_base(derived.data(), first.secret_key.data()), 0);
  EXPECT_EQ(derived, first.public_key);

  std::filesystem::remove(root_ + "/gateway.pub");
  ASSERT_TRUE(LoadOrCreateGatewayKey(root_, &second, &created, &error)) << error;
  EXPECT_FALSE(created);
  EXPECT_EQ(second.secret_key, first.secret_key);
  EXPECT_EQ(second.public_key, first.public_key);
  EXPECT_EQ(Read(root_ + "/gateway.pub"), pub);  // rewritten
  EXPECT_FALSE(std::filesystem::exists(root_ + "/gateway.key.tmp"));
}

TEST_F(StateDirTest, MalformedKeyIsAnErrorAndNotOverwritten) {
  std::ofstream(root_ + "/gateway.key") << "not hex\n";
  KeyPair key;
  bool created = false;
  std::string error;
  EXPECT_FALSE(LoadOrCreateGatewayKey(root_, &key, &created, &error));
  EXPECT_NE(error.find("malformed"), std::string::npos) << error;
  EXPECT_EQ(Read(root_ + "/gateway.key"), "not hex\n");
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
