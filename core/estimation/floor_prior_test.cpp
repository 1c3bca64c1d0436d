#include "core/estimation/floor_prior.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/estimation/track_filter.h"

namespace uwb {
namespace {

TEST(FloorPrior, TruncateNormalMatchesTheClosedFormCases) {
  // Symmetric cut at +-1 sigma: mean 0, variance 1 - 2 phi(1) / (2 Phi(1) - 1) = 0.2911.
  TruncatedMoments m = TruncateNormal(-1, 1, 1);
  EXPECT_NEAR(m.mean, 0, 1e-6);
  EXPECT_NEAR(m.variance, 0.2911, 1e-3);
  // Half-line cut: mean sigma sqrt(2/pi), variance sigma^2 (1 - 2/pi).
  m = TruncateNormal(0, 1e6f, 2);
  EXPECT_NEAR(m.mean, 2 * std::sqrt(2 / 3.14159265), 1e-3);
  EXPECT_NEAR(m.variance, 4 * (1 - 2 / 3.14159265), 1e-3);
  // A cut far inside a wide Gaussian: nearly uniform.
  m = TruncateNormal(-0.5f, 1.5f, 100);
  EXPECT_NEAR(m.mean, 0.5, 1e-3);
  EXPECT_NEAR(m.variance, 4.0 / 12, 1e-3);
  // A wide interval far in the tail: its near end.
  m = TruncateNormal(50, 60, 1);
  EXPECT_NEAR(m.mean, 50, 1e-3);
}

TEST(FloorPrior, FloorChordOfAnLShapedFloor) {
  SiteBounds b;
  const Vector2 v[] = {{0, 0}, {30, 0}, {30, 2}, {19, 2}, {19, 10}, {17, 10}, {17, 2}, {0, 2}};
  for (const Vector2& p : v) b.vertices[b.vertex_count++] = p;
  ASSERT_TRUE(b.Validate().ok());
  Scalar lo = 0, hi = 0;
  ASSERT_TRUE(FloorChord(b, Vector2(8, 0.5f), Vector2(0, 1), &lo, &hi));  // across the corridor
  EXPECT_NEAR(lo, -0.5, 1e-5);
  EXPECT_NEAR(hi, 1.5, 1e-5);
  ASSERT_TRUE(FloorChord(b, Vector2(18, 1), Vector2(0, 1), &lo, &hi));  // into the side room
  EXPECT_NEAR(lo, -1, 1e-5);
  EXPECT_NEAR(hi, 9, 1e-5);
  ASSERT_TRUE(FloorChord(b, Vector2(8, -1), Vector2(0, 1), &lo, &hi));  // off the floor: nearest part
  EXPECT_NEAR(lo, 1, 1e-5);
  EXPECT_NEAR(hi, 3, 1e-5);
  EXPECT_FALSE(FloorChord(b, Vector2(40, 5), Vector2(0, 1), &lo, &hi));
  EXPECT_FALSE(FloorChord(SiteBounds{}, Vector2(8, 1), Vector2(0, 1), &lo, &hi));
}

// Two anchors at the ends of a corridor observe x, hardly y: an estimate against the wall with a
// wide y moves to the corridor's middle with a uniform variance; x, well known, stays.
TEST(FloorPrior, UnobservedDirectionMovesToTheMiddleOfTheFloor) {
  const SiteBounds b = SiteBounds::Box(0, 0, 30, 2);
  TrackFilter<2> f;
  Matrix3 cov = Matrix3::Zero();
  cov(0, 0) = 0.01f;
  cov(1, 1) = 25;  // sigma 5 m across a 2 m corridor
  f.Initialise(Vector3(8, 0.05f, 1), cov, 1);
  f.TruncateToFloor(b);
  EXPECT_NEAR(f.SitePosition().x(), 8, 1e-4);
  EXPECT_NEAR(f.SitePosition().y(), 1, 0.02);
  EXPECT_NEAR(f.SitePositionCovariance()(1, 1), 4.0 / 12, 0.02);
  EXPECT_NEAR(f.SitePositionCovariance()(0, 0), 0.01, 1e-4);
  // A confident estimate is left alone.
  TrackFilter<2> g;
  cov(1, 1) = 0.01f;
  g.Initialise(Vector3(8, 0.8f, 1), cov, 1);
  g.TruncateToFloor(b);
  EXPECT_NEAR(g.SitePosition().y(), 0.8, 1e-5);
  EXPECT_NEAR(g.SitePositionCovariance()(1, 1), 0.01, 1e-5);
}

}  // namespace
}  // namespace uwb
