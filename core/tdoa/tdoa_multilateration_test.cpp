// Built twice: against uwb_core (Scalar = double) and uwb_core_mcu (Scalar = float). Tolerances
// depend on the Scalar.
#include "core/tdoa/tdoa_multilateration.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace uwb {
namespace {

constexpr bool kFloat = sizeof(Scalar) == 4;
constexpr double kExactTol = kFloat ? 5e-3 : 1e-6;

Vector3 V(double x, double y, double z) {
  return Vector3(static_cast<Scalar>(x), static_cast<Scalar>(y), static_cast<Scalar>(z));
}

// Arrivals in metres: distance + emission offset (computed in double from the anchors as stored).
std::vector<Scalar> Arrivals(const std::vector<Vector3>& anchors, const Eigen::Vector3d& tag, double emission_m) {
  std::vector<Scalar> r;
  for (const Vector3& a : anchors) r.push_back(static_cast<Scalar>((a.cast<double>() - tag).norm() + emission_m));
  return r;
}

Result<TdoaSolution> Solve(const std::vector<Vector3>& anchors, const std::vector<Scalar>& arrivals,
                           const TdoaOptions& o = {}, Scalar sigma = Scalar(0.05), const Scalar* sigmas = nullptr) {
  TdoaInput in;
  in.anchor_positions = anchors.data();
  in.arrivals_m = arrivals.data();
  in.sigmas_m = sigmas;
  in.count = anchors.size();
  in.default_sigma_m = sigma;
  return SolveTdoa(in, o);
}

TdoaOptions FixedHeight(double z) {
  TdoaOptions o;
  o.fixed_height_mode = true;
  o.fixed_height = static_cast<Scalar>(z);
  return o;
}

TdoaOptions HeightRange(double lo, double hi) {
  TdoaOptions o;
  o.has_height_range = true;
  o.z_min_m = static_cast<Scalar>(lo);
  o.z_max_m = static_cast<Scalar>(hi);
  return o;
}

// A 10 m x 8 m room, anchor heights 0.4-2.9 m.
std::vector<Vector3> RoomAnchors() {
  return {V(0, 0, 0.5), V(10, 0, 2.8), V(10, 8, 0.4), V(0, 8, 2.9), V(5, -1, 1.6), V(5, 9, 2.2)};
}

// A hall section: 8 anchors on a 9 m ceiling, 20 m grid, offset from the origin as on a real site.
std::vector<Vector3> CeilingAnchors() {
  std::vector<Vector3> a;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 2; ++j) a.push_back(V(120 + 20.0 * i, 340 + 20.0 * j + (i % 2) * 3, 9.0));
  return a;
}

bool HasText(const Status& s, const char* text) { return std::strstr(s.message(), text) != nullptr; }

TEST(TdoaMultilaterationTest, Exact3DWithUnknownEmission) {
  const auto anchors = RoomAnchors();
  for (const Eigen::Vector3d& tag : {Eigen::Vector3d(3, 4, 1.2), Eigen::Vector3d(9, 1, 0.1),
                                    Eigen::Vector3d(5, 4, 2.5), Eigen::Vector3d(0.5, 7.5, 1.8)}) {
    for (double emission : {0.0, -37.25, 812.5}) {
      const auto r = Solve(anchors, Arrivals(anchors, tag, emission));
      ASSERT_TRUE(r.ok()) << r.status().message();
      EXPECT_LT((r->position.cast<double>() - tag).norm(), kExactTol);
      EXPECT_NEAR(r->emission_m, emission, kFloat ? 1e-2 : 1e-6);
      EXPECT_LT(r->rms_residual_m, kExactTol);
      EXPECT_GT(r->covariance.determinant(), 0);
      EXPECT_GT(r->dop.gdop, r->dop.pdop);
    }
  }
}

TEST(TdoaMultilaterationTest, Exact2DFixedHeight) {
  const std::vector<Vector3> anchors = {V(0, 0, 2.5), V(12, 0, 2.5), V(12, 9, 2.5), V(0, 9, 2.5), V(6, 10, 2.7)};
  for (const Eigen::Vector3d& tag : {Eigen::Vector3d(3, 4, 1.0), Eigen::Vector3d(11, 8, 1.0),
                                    Eigen::Vector3d(6, 0.5, 1.0)}) {
    const auto r = Solve(anchors, Arrivals(anchors, tag, 4.0), FixedHeight(1.0));
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_LT((r->position.cast<double>() - tag).norm(), kExactTol);
    EXPECT_EQ(r->position.z(), Scalar(1.0));
    EXPECT_EQ(r->covariance(2, 2), 0);
    EXPECT_EQ(r->dop.vdop, 0);
  }
}

TEST(TdoaMultilaterationTest, CeilingAnchorsNeedAHeightRange) {
  const auto anchors = CeilingAnchors();
  const Eigen::Vector3d tag(147, 351, 1.2);
  const auto arrivals = Arrivals(anchors, tag, 12.0);
  const auto ambiguous = Solve(anchors, arrivals);
  ASSERT_FALSE(ambiguous.ok());
  EXPECT_EQ(ambiguous.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(ambiguous.status(), "mirror")) << ambiguous.status().message();

  for (const Eigen::Vector3d& t : {tag, Eigen::Vector3d(125, 342, 0.3), Eigen::Vector3d(170, 362, 2.8)}) {
    const auto r = Solve(anchors, Arrivals(anchors, t, 12.0), HeightRange(0, 3));
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_LT((r->position.cast<double>() - t).norm(), kFloat ? 3e-2 : 1e-5) << t.x() << "," << t.y() << "," << t.z();
    EXPECT_GT(r->dop.vdop, 0);
  }
  // 2D with the height known works too.
  const auto flat = Solve(anchors, arrivals, FixedHeight(1.2));
  ASSERT_TRUE(flat.ok()) << flat.status().message();
  EXPECT_LT((flat->position.cast<double>() - tag).norm(), kFloat ? 2e-2 : 1e-6);
}

TEST(TdoaMultilaterationTest, InitialGuessAllowsMinimalAnchorCount) {
  const std::vector<Vector3> anchors = {V(0, 0, 2.5), V(12, 0, 2.5), V(12, 9, 2.5), V(0, 9, 2.4)};
  const Eigen::Vector3d tag(4, 5, 1.0);
  const std::vector<Vector3> three(anchors.begin(), anchors.begin() + 3);
  const auto no_guess = Solve(three, Arrivals(three, tag, 0), FixedHeight(1.0));
  ASSERT_FALSE(no_guess.ok());
  EXPECT_EQ(no_guess.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(no_guess.status(), "too few")) << no_guess.status().message();
  TdoaOptions o = FixedHeight(1.0);
  o.has_initial_guess = true;
  o.initial_guess = V(4.5, 4.4, 1.0);
  const auto r = Solve(three, Arrivals(three, tag, 0), o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LT((r->position.cast<double>() - tag).norm(), kExactTol);
}

TEST(TdoaMultilaterationTest, NoisyFixesMatchTheirCovariance) {
  const auto anchors = RoomAnchors();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.05);
  std::uniform_real_distribution<double> ux(1, 9), uy(1, 7), uz(0.3, 2.0);
  double nees3 = 0, nees2 = 0;
  int n3 = 0, n2 = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Eigen::Vector3d tag(ux(rng), uy(rng), uz(rng));
    auto arrivals = Arrivals(anchors, tag, 55.0);
    for (Scalar& a : arrivals) a += static_cast<Scalar>(noise(rng));
    const auto r3 = Solve(anchors, arrivals);
    ASSERT_TRUE(r3.ok()) << r3.status().message();
    const Eigen::Vector3d e3 = r3->position.cast<double>() - tag;
    nees3 += e3.dot(r3->covariance.cast<double>().inverse() * e3);
    ++n3;
    const auto r2 = Solve(anchors, arrivals, FixedHeight(tag.z()));
    ASSERT_TRUE(r2.ok()) << r2.status().message();
    const Eigen::Vector2d e2 = (r2->position.cast<double>() - tag).head<2>();
    nees2 += e2.dot(r2->covariance.topLeftCorner<2, 2>().cast<double>().inverse() * e2);
    ++n2;
  }
  // Mean NEES = dimension for a consistent covariance; 400 trials give +/- ~10 %.
  EXPECT_NEAR(nees3 / n3, 3.0, 0.6);
  EXPECT_NEAR(nees2 / n2, 2.0, 0.4);
}

TEST(TdoaMultilaterationTest, CeilingAnchorsNoisyFixesMatchTheirCovarianceOverSeeds) {
  // The hall's case: 8 ceiling anchors at 9 m, tags at 0.5-2 m; 2-D fixed height and 3-D with the
  // height range. 5 seeds x 100 fixes.
  const auto anchors = CeilingAnchors();
  double nees3 = 0, nees2 = 0;
  int n = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0, 0.06);
    std::uniform_real_distribution<double> ux(125, 175), uy(343, 360), uz(0.5, 2.0);
    for (int trial = 0; trial < 100; ++trial) {
      const Eigen::Vector3d tag(ux(rng), uy(rng), uz(rng));
      auto arrivals = Arrivals(anchors, tag, -20.0);
      for (Scalar& a : arrivals) a += static_cast<Scalar>(noise(rng));
      const auto r3 = Solve(anchors, arrivals, HeightRange(0, 3), Scalar(0.06));
      ASSERT_TRUE(r3.ok()) << r3.status().message();
      const Eigen::Vector3d e3 = r3->position.cast<double>() - tag;
      nees3 += e3.dot(r3->covariance.cast<double>().inverse() * e3);
      const auto r2 = Solve(anchors, arrivals, FixedHeight(tag.z()), Scalar(0.06));
      ASSERT_TRUE(r2.ok()) << r2.status().message();
      const Eigen::Vector2d e2 = (r2->position.cast<double>() - tag).head<2>();
      nees2 += e2.dot(r2->covariance.topLeftCorner<2, 2>().cast<double>().inverse() * e2);
      ++n;
    }
  }
  EXPECT_NEAR(nees3 / n, 3.0, 0.6);
  EXPECT_NEAR(nees2 / n, 2.0, 0.4);
}

TEST(TdoaMultilaterationTest, HuberResistsOneNlosArrival) {
  std::vector<Vector3> anchors = RoomAnchors();
  anchors.push_back(V(2, 4, 2.6));
  anchors.push_back(V(8, 4, 0.8));
  const Eigen::Vector3d tag(4, 3, 1.1);
  auto arrivals = Arrivals(anchors, tag, 3.0);
  arrivals[2] += Scalar(2.0);  // a late first path (NLOS), 2 m
  const auto plain = Solve(anchors, arrivals, FixedHeight(1.1));
  TdoaOptions robust = FixedHeight(1.1);
  robust.robust = true;
  const auto huber = Solve(anchors, arrivals, robust);
  ASSERT_TRUE(plain.ok() && huber.ok());
  const double plain_err = (plain->position.cast<double>() - tag).norm();
  const double huber_err = (huber->position.cast<double>() - tag).norm();
  EXPECT_GT(plain_err, 0.2);
  EXPECT_LT(huber_err, plain_err / 3);
  EXPECT_GE(huber->downweighted, 1);
}

TEST(TdoaMultilaterationTest, TagNearAnAnchorWithFewArrivalsStillSolves) {
  // A blink from tdoa_bench (paper-room's five anchors, tag 1.3 m from the first, 4-5 cm noise): the
  // descent from the closed form runs off along a hyperbola; the retry from the first-heard anchor
  // finds the fix.
  const std::vector<Vector3> anchors = {V(2.77, 0.07, 0.91), V(0.81, 3.63, 3.01), V(6.72, 3.65, 2.64),
                                        V(0.81, 6.38, 3.01), V(6.31, 7.66, 2.83)};
  const std::vector<Scalar> arrivals = {0, Scalar(2.4941), Scalar(3.2338), Scalar(4.4759), Scalar(6.0727)};
  const std::vector<Scalar> sigmas = {Scalar(0.0519), Scalar(0.0424), Scalar(0.0519), Scalar(0.0519), Scalar(0.0519)};
  const auto r = Solve(anchors, arrivals, FixedHeight(1.0), Scalar(0.05), sigmas.data());
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LT((r->position.cast<double>() - Eigen::Vector3d(3.102, 1.323, 1.0)).norm(), 0.1);
}

TEST(TdoaMultilaterationTest, DegenerateGeometryReported) {
  // Collinear anchors in xy.
  const std::vector<Vector3> line = {V(0, 0, 2), V(3, 0, 2.5), V(6, 0, 2), V(9, 0, 2.4), V(12, 0, 2)};
  const auto r = Solve(line, Arrivals(line, Eigen::Vector3d(4, 3, 1), 0), FixedHeight(1));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  // Too few for 3D without a guess.
  const auto room = RoomAnchors();
  const std::vector<Vector3> four(room.begin(), room.begin() + 4);
  const auto few = Solve(four, Arrivals(four, Eigen::Vector3d(3, 3, 1), 0));
  ASSERT_FALSE(few.ok());
  EXPECT_EQ(few.status().code(), StatusCode::kDegenerate);
}

TEST(TdoaMultilaterationTest, BadInputNamed) {
  const auto anchors = RoomAnchors();
  auto arrivals = Arrivals(anchors, Eigen::Vector3d(3, 3, 1), 0);
  TdoaInput in;
  in.count = anchors.size();
  EXPECT_EQ(SolveTdoa(in, {}).status().code(), StatusCode::kInvalidArgument);
  arrivals[1] = std::numeric_limits<Scalar>::quiet_NaN();
  const auto nan = Solve(anchors, arrivals);
  EXPECT_EQ(nan.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(HasText(nan.status(), "arrival")) << nan.status().message();
  arrivals[1] = Scalar(3e8);  // raw c * t: must be relative to a nearby origin
  EXPECT_EQ(Solve(anchors, arrivals).status().code(), StatusCode::kInvalidArgument);
  arrivals[1] = 5;
  TdoaOptions o;
  o.robust = true;
  o.huber_k = 0;
  EXPECT_EQ(Solve(anchors, arrivals, o).status().code(), StatusCode::kInvalidArgument);
}

TEST(TdoaMultilaterationTest, DopMatchesSolver) {
  const auto anchors = RoomAnchors();
  const Eigen::Vector3d tag(3, 4, 1.2);
  const auto r = Solve(anchors, Arrivals(anchors, tag, 0), {}, Scalar(1));
  ASSERT_TRUE(r.ok());
  const auto dop = ComputeTdoaDop(anchors.data(), anchors.size(), tag.cast<Scalar>(), false);
  ASSERT_TRUE(dop.ok()) << dop.status().message();
  EXPECT_NEAR(dop->pdop, r->dop.pdop, kFloat ? 1e-3 : 1e-6);
  EXPECT_NEAR(dop->gdop, r->dop.gdop, kFloat ? 1e-3 : 1e-6);
  EXPECT_NEAR(std::sqrt(r->covariance.trace()), r->dop.pdop, kFloat ? 1e-3 : 1e-6);
  const auto r2 = Solve(anchors, Arrivals(anchors, tag, 0), FixedHeight(1.2), Scalar(1));
  const auto dop2 = ComputeTdoaDop(anchors.data(), anchors.size(), tag.cast<Scalar>(), true);
  ASSERT_TRUE(r2.ok() && dop2.ok());
  EXPECT_NEAR(dop2->hdop, r2->dop.hdop, kFloat ? 1e-3 : 1e-6);
  // TDoA loses one degree of freedom to the emission time: worse than ranging with the same anchors.
  const auto twr = ComputeDop(anchors.data(), anchors.size(), tag.cast<Scalar>(), false);
  ASSERT_TRUE(twr.ok());
  EXPECT_GT(dop->pdop, twr->pdop);
}

}  // namespace
}  // namespace uwb
