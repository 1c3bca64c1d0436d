#include "core/common/status.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(StatusTest, DefaultIsOk) {
  Status s;
  EXPECT_TRUE(s.ok());
  EXPECT_STREQ(s.message(), "");
  EXPECT_STREQ(StatusCodeName(s.code()), "ok");
}

TEST(StatusTest, CarriesCodeAndMessage) {
  Status s(StatusCode::kDegenerate, "anchors are collinear");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kDegenerate);
  EXPECT_STREQ(s.message(), "anchors are collinear");
  EXPECT_STREQ(StatusCodeName(s.code()), "degenerate");
}

TEST(ResultTest, HoldsValueOrStatus) {
  Result<int> good(42);
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(*good, 42);
  Result<int> bad(Status(StatusCode::kNotFound, "no such anchor"));
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace uwb
