#include "daemon/firmware/release_key_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>

#include "daemon/firmware/firmware_test_util.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

TEST(ReleaseKeyFile, RoundTripsModesAndNeverOverwrites) {
  testing_util::TempDir dir;
  firmware_test::ReleaseKey key;
  const std::string path = dir.File("release");
  ASSERT_TRUE(WriteReleaseKeyPair(path, key.pub, key.secret).ok());
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto pub = ReadReleasePublicKey(path + ".pub");
  ASSERT_TRUE(pub.ok()) << pub.status().ToString();
  EXPECT_EQ(*pub, key.pub);
  auto secret = ReadReleaseSecretKey(path);
  ASSERT_TRUE(secret.ok()) << secret.status().ToString();
  EXPECT_EQ(*secret, key.secret);
  EXPECT_EQ(WriteReleaseKeyPair(path, key.pub, key.secret).code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(*ReadReleasePublicKey(path + ".pub"), key.pub);
}

TEST(ReleaseKeyFile, MalformedKeysNameTheFile) {
  testing_util::TempDir dir;
  const std::string path = dir.File("bad.pub");
  { std::ofstream(path) << "abcd\n"; }
  auto r = ReadReleasePublicKey(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(r.status().message()).find(path + " is not 64 hex digits"), std::string::npos);
  EXPECT_EQ(ReadReleasePublicKey(dir.File("missing.pub")).status().code(), StatusCode::kNotFound);
  // A secret whose embedded public half was changed.
  firmware_test::ReleaseKey key;
  key.secret[40] ^= 1;
  const std::string sk = dir.File("sk");
  ASSERT_TRUE(WriteReleaseKeyPair(sk, key.pub, key.secret).ok());
  EXPECT_EQ(ReadReleaseSecretKey(sk).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace uwb
