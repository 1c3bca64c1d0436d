#include "core/common/status.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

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

TEST(StatusTest, OwnedMessageOutlivesItsSourceAndIsSharedByCopies) {
  Status copy;
  {
    std::string id = "A-very-long-id";
    Status s(StatusCode::kInvalidArgument, "anchor id \"" + id + "\" is 14 characters");
    id.assign(40, 'x');  // the Status owns its text: changing the source changes nothing
    copy = s;
    EXPECT_EQ(copy.message(), s.message()) << "copies share one string, no second allocation";
  }
  EXPECT_FALSE(copy.ok());
  EXPECT_STREQ(copy.message(), "anchor id \"A-very-long-id\" is 14 characters");
  Status moved = std::move(copy);  // a move is a copy: the moved-from one still reads its text
  EXPECT_STREQ(copy.message(), "anchor id \"A-very-long-id\" is 14 characters");  // NOLINT(bugprone-use-after-move)
  EXPECT_STREQ(moved.message(), copy.message());
}

TEST(StatusTest, ToStringNamesTheCode) {
  EXPECT_EQ(Status::Ok().ToString(), "ok");
  EXPECT_EQ(Status(StatusCode::kNotFound, "no anchor A7").ToString(), "not_found: no anchor A7");
  EXPECT_EQ(Status(StatusCode::kDataLoss, std::string("database x is corrupt")).ToString(),
            "data_loss: database x is corrupt");
}

TEST(ResultTest, FromOkStatusWithoutValueIsAnInternalFailure) {
  Result<int> r(Status::Ok());
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInternal);
  EXPECT_STREQ(r.status().message(), "Result built from an OK Status without a value");
}

struct NoDefault {
  explicit NoDefault(int v) : value(v) {}
  int value;
};

TEST(ResultTest, HoldsTypesWithoutDefaultConstructor) {
  Result<NoDefault> good(NoDefault(7));
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(good->value, 7);
  EXPECT_TRUE(good.status().ok());
  Result<NoDefault> bad(Status(StatusCode::kNotFound, "none"));
  EXPECT_FALSE(bad.ok());
}

TEST(ResultTest, MoveOnlyValueLeavesATemporaryByValue) {
  Result<std::unique_ptr<int>> r(std::make_unique<int>(5));
  ASSERT_TRUE(r.ok());
  std::unique_ptr<int> p = std::move(r).value();
  EXPECT_EQ(*p, 5);
  Result<std::unique_ptr<const int>> converted = std::make_unique<int>(6);  // converting constructor
  ASSERT_TRUE(converted.ok());
  EXPECT_EQ(**converted, 6);
}

// Reading the value of a failed Result must stop the program in every build, also with -DNDEBUG
// (the ci preset) where an assert would compile to nothing.
TEST(ResultDeathTest, ValueOfFailedResultTraps) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  Result<int> bad(Status(StatusCode::kNotFound, "no such anchor"));
  EXPECT_DEATH({ int v = bad.value(); (void)v; }, "");
  EXPECT_DEATH({ int v = *bad; (void)v; }, "");
  Result<NoDefault> none(Status(StatusCode::kInternal, "x"));
  EXPECT_DEATH({ int v = none->value; (void)v; }, "");
  EXPECT_DEATH({ int v = std::move(bad).value(); (void)v; }, "");
}

}  // namespace
}  // namespace uwb
