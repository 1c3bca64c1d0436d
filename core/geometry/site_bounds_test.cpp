#include "core/geometry/site_bounds.h"

#include <gtest/gtest.h>

#include <string>

namespace uwb {
namespace {

TEST(SiteBoundsTest, DefaultContainsEverything) {
  const SiteBounds b;
  EXPECT_TRUE(b.empty());
  EXPECT_TRUE(b.Validate().ok());
  EXPECT_TRUE(b.Contains(Vector3(1e4, -1e4, 50)));
}

TEST(SiteBoundsTest, BoxContainsInsideAndMarginOnly) {
  const SiteBounds b = SiteBounds::Box(0, 0, 10, 8);
  ASSERT_TRUE(b.Validate().ok());
  EXPECT_TRUE(b.Contains(Vector3(5, 4, 1)));
  EXPECT_FALSE(b.Contains(Vector3(-0.3, 4, 1)));
  EXPECT_TRUE(b.Contains(Vector3(-0.3, 4, 1), Scalar(0.5)));
  EXPECT_FALSE(b.Contains(Vector3(5, 8.6, 1), Scalar(0.5)));
  EXPECT_NEAR(b.FloorDistance(Vector2(13, 4)), 3.0, 1e-5);
  EXPECT_NEAR(b.FloorDistance(Vector2(13, 12)), 5.0, 1e-5);
  EXPECT_NEAR((b.ClosestFloorPoint(Vector2(13, 4)) - Vector2(10, 4)).norm(), 0, 1e-5);
  EXPECT_NEAR((b.ClosestFloorPoint(Vector2(5, 5)) - Vector2(5, 5)).norm(), 0, 1e-6);
}

TEST(SiteBoundsTest, ConcavePolygonExcludesTheNotch) {
  // An L-shaped room: the square [5,10]x[4,8] is not part of it.
  SiteBounds b;
  const Vector2 l[] = {{0, 0}, {10, 0}, {10, 4}, {5, 4}, {5, 8}, {0, 8}};
  for (const Vector2& v : l) b.vertices[b.vertex_count++] = v;
  ASSERT_TRUE(b.Validate().ok());
  EXPECT_TRUE(b.Contains(Vector3(2, 6, 0)));
  EXPECT_TRUE(b.Contains(Vector3(8, 2, 0)));
  EXPECT_FALSE(b.Contains(Vector3(8, 6, 0)));
}

TEST(SiteBoundsTest, HeightRange) {
  SiteBounds b = SiteBounds::Box(0, 0, 10, 8);
  b.has_height = true;
  b.z_min_m = 0;
  b.z_max_m = 3;
  EXPECT_TRUE(b.Contains(Vector3(1, 1, 2.9)));
  EXPECT_FALSE(b.Contains(Vector3(1, 1, 3.5)));
  EXPECT_FALSE(b.Contains(Vector3(1, 1, -1)));
}

TEST(SiteBoundsTest, ValidateNamesTheProblem) {
  SiteBounds b;
  b.vertex_count = 2;
  EXPECT_NE(std::string(b.Validate().message()).find("at least 3"), std::string::npos);
  SiteBounds bow;  // a bow tie: edges cross
  const Vector2 v[] = {{0, 0}, {4, 4}, {4, 0}, {0, 6}};
  for (const Vector2& p : v) bow.vertices[bow.vertex_count++] = p;
  EXPECT_NE(std::string(bow.Validate().message()).find("cross"), std::string::npos);
  // An invalid SiteBounds never blocks a position.
  EXPECT_TRUE(bow.Contains(Vector3(100, 100, 0)));
  SiteBounds flat;
  const Vector2 f[] = {{0, 0}, {5, 0}, {10, 0}};
  for (const Vector2& p : f) flat.vertices[flat.vertex_count++] = p;
  EXPECT_NE(std::string(flat.Validate().message()).find("area"), std::string::npos);
  SiteBounds h;
  h.has_height = true;
  h.z_min_m = 2;
  h.z_max_m = 1;
  EXPECT_FALSE(h.Validate().ok());
}

}  // namespace
}  // namespace uwb
