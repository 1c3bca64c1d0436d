#include "core/estimation/anchor_table.h"

#include <limits>

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(AnchorTable, AddFindAndIndices) {
  AnchorTable t;
  auto a = t.Add(10, Vector3(1, 2, 3), Scalar(0.05));
  auto b = t.Add(7, Vector3(4, 5, 6));
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(*a, 0);
  EXPECT_EQ(*b, 1);
  EXPECT_EQ(t.size(), 2u);
  EXPECT_EQ(t.Find(7), 1);
  EXPECT_EQ(t.Find(10), 0);
  EXPECT_EQ(t.Find(99), kNoAnchor);
  EXPECT_EQ(t.at(0).range_bias_m, Scalar(0.05));
  EXPECT_EQ(t.at(1).position, Vector3(4, 5, 6));
}

TEST(AnchorTable, RejectsDuplicateNonFiniteAndOverflow) {
  AnchorTable t;
  ASSERT_TRUE(t.Add(1, Vector3::Zero()).ok());
  EXPECT_EQ(t.Add(1, Vector3::Ones()).status().code(), StatusCode::kAlreadyExists);
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  EXPECT_EQ(t.Add(2, Vector3(nan, 0, 0)).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(t.Add(2, Vector3::Zero(), nan).status().code(), StatusCode::kInvalidArgument);
  for (uint32_t id = 100; t.size() < kMaxAnchors; ++id) ASSERT_TRUE(t.Add(id, Vector3::Zero()).ok());
  EXPECT_EQ(t.Add(5000, Vector3::Zero()).status().code(), StatusCode::kResourceExhausted);
  t.Clear();
  EXPECT_EQ(t.size(), 0u);
  EXPECT_EQ(t.Find(1), kNoAnchor);
}

}  // namespace
}  // namespace uwb
