#include "core/common/c_string.h"

#include <gtest/gtest.h>

#include <cstring>

namespace uwb {
namespace {

TEST(CopyCString, CopiesWhatFitsAndAlwaysTerminates) {
  char four[4];
  std::memset(four, 'x', sizeof four);
  EXPECT_EQ(CopyCString(four, "ab"), 2u);
  EXPECT_STREQ(four, "ab");
  EXPECT_EQ(CopyCString(four, "abcdef"), 3u);
  EXPECT_STREQ(four, "abc");
  EXPECT_EQ(CopyCString(four, nullptr), 0u);
  EXPECT_STREQ(four, "");
  char one[1] = {'x'};
  EXPECT_EQ(CopyCString(one, sizeof one, "abc"), 0u);
  EXPECT_EQ(one[0], '\0');
}

}  // namespace
}  // namespace uwb
