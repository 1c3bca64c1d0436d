// Built twice: against uwb_core (Scalar = double) and uwb_core_mcu (Scalar = float), so every case
// here also proves the float build works. Tolerances depend on the Scalar.
#include "core/geometry/multilateration.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "core/geometry/anchor_geometry.h"

namespace uwb {
namespace {

constexpr bool kFloat = sizeof(Scalar) == 4;
// Exact ranges reproduce the position to this, metres.
constexpr double kExactTol = kFloat ? 2e-3 : 1e-6;

Vector3 V(double x, double y, double z) {
  return Vector3(static_cast<Scalar>(x), static_cast<Scalar>(y), static_cast<Scalar>(z));
}

// Ranges computed in double from the anchors as stored.
std::vector<Scalar> ExactRanges(const std::vector<Vector3>& anchors, const Eigen::Vector3d& tag) {
  std::vector<Scalar> r;
  for (const Vector3& a : anchors) r.push_back(static_cast<Scalar>((a.cast<double>() - tag).norm()));
  return r;
}

Result<MultilaterationSolution> Solve(const std::vector<Vector3>& anchors, const std::vector<Scalar>& ranges,
                                      const MultilaterationOptions& o = {}, Scalar sigma = Scalar(0.1),
                                      const Scalar* sigmas = nullptr) {
  MultilaterationInput in;
  in.anchor_positions = anchors.data();
  in.ranges_m = ranges.data();
  in.sigmas_m = sigmas;
  in.count = anchors.size();
  in.default_sigma_m = sigma;
  return Multilaterate(in, o);
}

MultilaterationOptions FixedHeight(double z) {
  MultilaterationOptions o;
  o.fixed_height_mode = true;
  o.fixed_height = static_cast<Scalar>(z);
  return o;
}

// A 10 m x 8 m room with anchor heights spread between 0.4 m and 2.9 m.
std::vector<Vector3> RoomAnchors() {
  return {V(0, 0, 0.5), V(10, 0, 2.8), V(10, 8, 0.4), V(0, 8, 2.9), V(5, -1, 1.6), V(5, 9, 2.2)};
}

// The paper's five anchors (shared/reference/paper-facts.md).
std::vector<Vector3> PaperAnchors() {
  return {V(0.81, 3.63, 3.01), V(0.81, 6.38, 3.01), V(6.31, 7.66, 2.83), V(6.72, 3.65, 2.64),
          V(2.77, 0.07, 0.91)};
}

bool HasText(const Status& s, const char* text) { return std::strstr(s.message(), text) != nullptr; }

TEST(MultilaterationTest, Exact3D) {
  const auto anchors = RoomAnchors();
  for (const Eigen::Vector3d& tag : {Eigen::Vector3d(3, 4, 1.2), Eigen::Vector3d(9, 1, 0.1),
                                    Eigen::Vector3d(5, 4, 2.5), Eigen::Vector3d(0.5, 7.5, 1.8)}) {
    const auto r = Solve(anchors, ExactRanges(anchors, tag));
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_LT((r->position.cast<double>() - tag).norm(), kExactTol);
    EXPECT_LT(r->rms_residual_m, kExactTol);
    EXPECT_GT(r->covariance.determinant(), 0);
    EXPECT_LE(r->iterations, 30);
  }
}

TEST(MultilaterationTest, LargeSiteCoordinatesKeepPrecision) {
  // A site frame far from the origin: centring on the anchors keeps float accuracy.
  auto anchors = RoomAnchors();
  const Eigen::Vector3d offset(5000, -3000, 100);
  for (Vector3& a : anchors) a += offset.cast<Scalar>();
  const Eigen::Vector3d tag = Eigen::Vector3d(3, 4, 1.2) + offset;
  const auto r = Solve(anchors, ExactRanges(anchors, tag));
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LT((r->position.cast<double>() - tag).norm(), kFloat ? 5e-3 : 1e-6);
}

TEST(MultilaterationTest, StartsFromInitialGuess) {
  const auto anchors = RoomAnchors();
  const Eigen::Vector3d tag(7, 2, 1.0);
  MultilaterationOptions o;
  o.has_initial_guess = true;
  o.initial_guess = V(6, 3, 1.5);
  const auto r = Solve(anchors, ExactRanges(anchors, tag), o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LT((r->position.cast<double>() - tag).norm(), kExactTol);
  o.max_iterations = 1;
  o.initial_guess = V(-50, 40, 30);
  EXPECT_EQ(Solve(anchors, ExactRanges(anchors, tag), o).status().code(), StatusCode::kNotConverged);
}

TEST(MultilaterationTest, FixedHeight2D) {
  const auto anchors = PaperAnchors();
  const Eigen::Vector3d tag(4.2, 5.1, 1.0);
  const auto r = Solve(anchors, ExactRanges(anchors, tag), FixedHeight(1.0));
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LT((r->position.cast<double>() - tag).norm(), kExactTol);
  EXPECT_EQ(r->position.z(), Scalar(1.0));
  EXPECT_EQ(r->covariance(2, 2), 0);
  EXPECT_EQ(r->covariance(0, 2), 0);
  EXPECT_GT(r->covariance(0, 0), 0);
  EXPECT_EQ(r->dop.vdop, 0);
  EXPECT_EQ(r->dop.hdop, r->dop.pdop);
  // Anchors all at one height are fine in 2D (the mirror is excluded by the known height).
  const std::vector<Vector3> ceiling = {V(0, 0, 3), V(8, 0, 3), V(8, 6, 3), V(0, 6, 3)};
  const Eigen::Vector3d t2(2, 5, 0.8);
  const auto c = Solve(ceiling, ExactRanges(ceiling, t2), FixedHeight(0.8));
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_LT((c->position.cast<double>() - t2).norm(), kExactTol);
  // A wrong assumed height shows in the residual instead of being hidden.
  const auto wrong = Solve(ceiling, ExactRanges(ceiling, t2), FixedHeight(0.0));
  ASSERT_TRUE(wrong.ok());
  EXPECT_GT(wrong->rms_residual_m, 0.05);
}

// Monte-Carlo: the reported covariance must match the scatter of the estimates (NEES ~ dimension).
void CheckConsistency(const std::vector<Vector3>& anchors, const Eigen::Vector3d& tag,
                      const MultilaterationOptions& o, int dim) {
  std::mt19937 rng(1234);
  const std::vector<Scalar> sigmas = [&] {
    std::vector<Scalar> s;
    for (size_t i = 0; i < anchors.size(); ++i) s.push_back(static_cast<Scalar>(0.03 + 0.02 * i));
    return s;
  }();
  const auto exact = ExactRanges(anchors, tag);
  const int n = 3000;
  double nees_sum = 0;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d predicted = Eigen::Matrix3d::Zero();
  for (int k = 0; k < n; ++k) {
    std::vector<Scalar> noisy = exact;
    for (size_t i = 0; i < noisy.size(); ++i) {
      std::normal_distribution<double> noise(0.0, static_cast<double>(sigmas[i]));
      noisy[i] += static_cast<Scalar>(noise(rng));
    }
    const auto r = Solve(anchors, noisy, o, Scalar(0.1), sigmas.data());
    ASSERT_TRUE(r.ok()) << r.status().message();
    const Eigen::Vector3d e = r->position.cast<double>() - tag;
    const Eigen::Matrix3d p = r->covariance.cast<double>();
    if (dim == 3) {
      nees_sum += e.dot(p.inverse() * e);
    } else {
      const Eigen::Vector2d e2 = e.head<2>();
      nees_sum += e2.dot(p.topLeftCorner<2, 2>().inverse() * e2);
    }
    scatter += e * e.transpose();
    predicted += p;
  }
  scatter /= n;
  predicted /= n;
  // Mean NEES of n draws of chi-square(dim): standard deviation sqrt(2 dim / n) (0.045 for 3D).
  const double nees = nees_sum / n;
  EXPECT_NEAR(nees, dim, 5 * std::sqrt(2.0 * dim / n)) << "NEES";
  for (int a = 0; a < dim; ++a) {
    EXPECT_NEAR(scatter(a, a) / predicted(a, a), 1.0, 0.12) << "axis " << a;
  }
}

TEST(MultilaterationTest, CovarianceMatchesMonteCarlo3D) {
  CheckConsistency(RoomAnchors(), Eigen::Vector3d(3, 4, 1.2), {}, 3);
}

TEST(MultilaterationTest, CovarianceMatchesMonteCarlo2D) {
  CheckConsistency(PaperAnchors(), Eigen::Vector3d(3, 5, 0.0), FixedHeight(0.0), 2);
}

TEST(MultilaterationTest, TooFewAnchors) {
  const auto anchors = RoomAnchors();
  const std::vector<Vector3> three(anchors.begin(), anchors.begin() + 3);
  const Eigen::Vector3d tag(3, 4, 1.2);
  auto r = Solve(three, ExactRanges(three, tag));
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(r.status(), "at least 4"));
  EXPECT_TRUE(Solve(three, ExactRanges(three, tag), FixedHeight(1.2)).ok());
  const std::vector<Vector3> two(anchors.begin(), anchors.begin() + 2);
  r = Solve(two, ExactRanges(two, tag), FixedHeight(1.2));
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(r.status(), "at least 3"));
  const MultilaterationInput null_input;  // null arrays
  EXPECT_EQ(Multilaterate(null_input, {}).status().code(), StatusCode::kInvalidArgument);
}

TEST(MultilaterationTest, CollinearAnchors) {
  const std::vector<Vector3> line = {V(0, 0, 1), V(2, 1, 1.5), V(4, 2, 2), V(6, 3, 2.5), V(9, 4.5, 3.25)};
  const Eigen::Vector3d tag(3, 5, 1);
  auto r = Solve(line, ExactRanges(line, tag));
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(r.status(), "collinear"));
  r = Solve(line, ExactRanges(line, tag), FixedHeight(1));
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  // Anchors on one vertical wall: not collinear in 3D, but collinear in xy -> no 2D fix.
  const std::vector<Vector3> wall = {V(0, 0, 0.3), V(0, 4, 2.9), V(0, 8, 0.5), V(0, 2, 2.5)};
  r = Solve(wall, ExactRanges(wall, tag), FixedHeight(1));
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(r.status(), "collinear in xy"));
  // Coincident anchors.
  const std::vector<Vector3> same(4, V(1, 1, 1));
  EXPECT_EQ(Solve(same, ExactRanges(same, tag)).status().code(), StatusCode::kDegenerate);
}

TEST(MultilaterationTest, CoplanarAnchorsIn3D) {
  // Four anchors at one height: the classic mirror ambiguity (tag at z = 0 or z = 6 fit equally).
  const std::vector<Vector3> ceiling = {V(0, 0, 3), V(8, 0, 3), V(8, 6, 3), V(0, 6, 3)};
  const Eigen::Vector3d tag(2, 5, 0.0);
  auto r = Solve(ceiling, ExactRanges(ceiling, tag));
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(r.status(), "coplanar"));
  // A tilted plane is just as ambiguous.
  std::vector<Vector3> tilted;
  for (const auto& xy : {Eigen::Vector2d(0, 0), Eigen::Vector2d(7, 1), Eigen::Vector2d(6, 8),
                         Eigen::Vector2d(-1, 5), Eigen::Vector2d(3, 3)}) {
    tilted.push_back(V(xy.x(), xy.y(), 1.0 + 0.2 * xy.x() + 0.1 * xy.y()));
  }
  r = Solve(tilted, ExactRanges(tilted, tag));
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(r.status(), "coplanar"));
}

TEST(MultilaterationTest, CoplanarCeilingAnchorsGiveA3DFixWhenTheHeightRangeIsBelowThem) {
  // Six anchors on a 7.5 m ceiling, a tag at 1.2 m: the height range 0..6.5 m (the site bounds)
  // puts it below the plane, so the mirror at 13.8 m is excluded and z is solved from the ranges.
  std::vector<Vector3> ceiling;
  for (const auto& xy : {Eigen::Vector2d(0, 0), Eigen::Vector2d(9, 1), Eigen::Vector2d(10, 8), Eigen::Vector2d(1, 9),
                         Eigen::Vector2d(5, -2), Eigen::Vector2d(4, 11)})
    ceiling.push_back(V(xy.x(), xy.y(), 7.5));
  MultilaterationOptions o;
  o.has_height_range = true;
  o.z_min_m = 0;
  o.z_max_m = Scalar(6.5);
  for (const Eigen::Vector3d& tag : {Eigen::Vector3d(3, 4, 1.2), Eigen::Vector3d(8, 2, 0.2), Eigen::Vector3d(-2, 9, 3.0)}) {
    auto r = Solve(ceiling, ExactRanges(ceiling, tag), o);
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_NEAR(r->position.x(), tag.x(), 1e-3);
    EXPECT_NEAR(r->position.y(), tag.y(), 1e-3);
    EXPECT_NEAR(r->position.z(), tag.z(), 1e-3);
    EXPECT_GT(r->dop.vdop, 0);
  }
  // Started above the ceiling (a bad guess), it still ends below it.
  o.has_initial_guess = true;
  o.initial_guess = Vector3(3, 4, 12);
  auto r = Solve(ceiling, ExactRanges(ceiling, Eigen::Vector3d(3, 4, 1.2)), o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_NEAR(r->position.z(), 1.2, 1e-3);
  o.has_initial_guess = false;
  // A height range that reaches the ceiling decides nothing: still the mirror ambiguity.
  o.z_max_m = Scalar(8);
  r = Solve(ceiling, ExactRanges(ceiling, Eigen::Vector3d(3, 4, 1.2)), o);
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(r.status(), "coplanar"));
  // A tag on the ceiling's plane has no z information: reported, not answered.
  o.z_min_m = Scalar(7.5);
  o.z_max_m = Scalar(9);
  r = Solve(ceiling, ExactRanges(ceiling, Eigen::Vector3d(3, 4, 7.5)), o);
  EXPECT_FALSE(r.ok());
  // A bad range is refused.
  o.z_min_m = Scalar(2);
  o.z_max_m = Scalar(1);
  EXPECT_EQ(Solve(ceiling, ExactRanges(ceiling, Eigen::Vector3d(3, 4, 1.2)), o).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(MultilaterationTest, NearlyCoplanarAnchorsReportMirrorAmbiguity) {
  // Heights differ by a few cm: formally 3D, but with 10 cm range noise the mirror position at
  // z ~ 6 m fits as well as the truth at z = 0. Must not return either one as a confident answer.
  const std::vector<Vector3> ceiling = {V(0, 0, 3.0), V(8, 0, 3.03), V(8, 6, 2.97), V(0, 6, 3.01)};
  const Eigen::Vector3d tag(2, 5, 0.0);
  MultilaterationOptions o;
  auto r = Solve(ceiling, ExactRanges(ceiling, tag), o, Scalar(0.1));
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate) << "position z " << (r.ok() ? r->position.z() : 0);
  EXPECT_TRUE(HasText(r.status(), "mirror"));
  // Turning the check off shows why it exists: one of two mirror answers comes back as if certain.
  o.check_mirror_ambiguity = false;
  r = Solve(ceiling, ExactRanges(ceiling, tag), o, Scalar(0.1));
  ASSERT_TRUE(r.ok());
  EXPECT_LT(std::sqrt(r->covariance(2, 2)), 0.5);
  // One low anchor resolves it.
  std::vector<Vector3> mixed = ceiling;
  mixed.push_back(V(4, 3, 0.3));
  r = Solve(mixed, ExactRanges(mixed, tag), {}, Scalar(0.1));
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LT((r->position.cast<double>() - tag).norm(), kExactTol);
}

TEST(MultilaterationTest, IllConditioned) {
  const auto anchors = RoomAnchors();
  const Eigen::Vector3d tag(3, 4, 1.2);
  MultilaterationOptions o;
  o.max_condition_number = Scalar(1.5);
  const auto r = Solve(anchors, ExactRanges(anchors, tag), o);
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate);
  EXPECT_TRUE(HasText(r.status(), "ill-conditioned"));
  // Seen from 640 km the 10 m layout subtends ~15 microradians: condition number ~1e10.
  const auto far = ComputeDop(anchors.data(), anchors.size(), V(5e5, 4e5, 1), false);
  EXPECT_EQ(far.status().code(), StatusCode::kDegenerate);
}

TEST(MultilaterationTest, RejectsBadInput) {
  const auto anchors = RoomAnchors();
  auto ranges = ExactRanges(anchors, Eigen::Vector3d(3, 4, 1.2));
  ranges[2] = -1;
  EXPECT_EQ(Solve(anchors, ranges).status().code(), StatusCode::kInvalidArgument);
  ranges[2] = std::numeric_limits<Scalar>::quiet_NaN();
  EXPECT_EQ(Solve(anchors, ranges).status().code(), StatusCode::kInvalidArgument);
  ranges = ExactRanges(anchors, Eigen::Vector3d(3, 4, 1.2));
  std::vector<Scalar> sigmas(anchors.size(), Scalar(0.1));
  sigmas[1] = 0;
  EXPECT_EQ(Solve(anchors, ranges, {}, Scalar(0.1), sigmas.data()).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(Solve(anchors, ranges, {}, Scalar(0)).status().code(), StatusCode::kInvalidArgument);
  auto bad = anchors;
  bad[0].x() = std::numeric_limits<Scalar>::infinity();
  EXPECT_EQ(Solve(bad, ranges).status().code(), StatusCode::kInvalidArgument);
}

TEST(MultilaterationTest, DopOfSymmetricLayouts) {
  const Scalar tol = kFloat ? Scalar(1e-5) : Scalar(1e-12);
  // Octahedron around the tag: sum u u^T = 2 I, unit covariance I/2.
  const std::vector<Vector3> octa = {V(1, 0, 0), V(-1, 0, 0), V(0, 1, 0), V(0, -1, 0), V(0, 0, 1), V(0, 0, -1)};
  auto d = ComputeDop(octa.data(), octa.size(), V(0, 0, 0), false);
  ASSERT_TRUE(d.ok()) << d.status().message();
  EXPECT_NEAR(d->pdop, std::sqrt(1.5), tol);
  EXPECT_NEAR(d->gdop, std::sqrt(1.5), tol);
  EXPECT_NEAR(d->hdop, 1.0, tol);
  EXPECT_NEAR(d->vdop, std::sqrt(0.5), tol);
  // Regular tetrahedron: sum u u^T = (4/3) I, unit covariance (3/4) I.
  const std::vector<Vector3> tetra = {V(1, 1, 1), V(1, -1, -1), V(-1, 1, -1), V(-1, -1, 1)};
  d = ComputeDop(tetra.data(), tetra.size(), V(0, 0, 0), false);
  ASSERT_TRUE(d.ok());
  EXPECT_NEAR(d->pdop, 1.5, tol);
  EXPECT_NEAR(d->hdop, std::sqrt(1.5), tol);
  EXPECT_NEAR(d->vdop, std::sqrt(0.75), tol);
  // Square in the tag's plane, 2D: sum u u^T = 2 I -> hdop 1.
  const std::vector<Vector3> square = {V(3, 0, 0), V(-3, 0, 0), V(0, 3, 0), V(0, -3, 0)};
  d = ComputeDop(square.data(), square.size(), V(0, 0, 0), true);
  ASSERT_TRUE(d.ok());
  EXPECT_NEAR(d->hdop, 1.0, tol);
  EXPECT_EQ(d->vdop, 0);
  // The same square is coplanar: no 3D DOP.
  EXPECT_EQ(ComputeDop(square.data(), square.size(), V(0, 0, 1), false).status().code(),
            StatusCode::kDegenerate);
  // Multilaterate reports the DOP of its solution.
  const Eigen::Vector3d tag(0.2, -0.1, 0.3);
  const auto r = Solve(tetra, ExactRanges(tetra, tag));
  ASSERT_TRUE(r.ok()) << r.status().message();
  d = ComputeDop(tetra.data(), tetra.size(), r->position, false);
  ASSERT_TRUE(d.ok());
  EXPECT_NEAR(r->dop.pdop, d->pdop, kFloat ? 1e-3 : 1e-9);
  EXPECT_NEAR(r->dop.vdop, d->vdop, kFloat ? 1e-3 : 1e-9);
}

TEST(MultilaterationTest, PaperAnchorsOverTheGrid) {
  // The paper's static test grid (x 2..6, y 2..8, tag at z = 0), exact ranges: 3D and 2D solve
  // exactly at every point; the DOP shows why the paper's z estimate was poor.
  const auto anchors = PaperAnchors();
  double max_hdop_2d = 0, max_vdop_3d = 0, min_vdop_3d = 1e9, max_err_3d = 0;
  int points = 0;
  for (int x = 2; x <= 6; ++x) {
    for (int y = 2; y <= 8; ++y) {
      const Eigen::Vector3d tag(x, y, 0.0);
      const auto ranges = ExactRanges(anchors, tag);
      const auto r3 = Solve(anchors, ranges);
      ASSERT_TRUE(r3.ok()) << "(" << x << "," << y << ") " << r3.status().message();
      max_err_3d = std::fmax(max_err_3d, (r3->position.cast<double>() - tag).norm());
      const auto r2 = Solve(anchors, ranges, FixedHeight(0.0));
      ASSERT_TRUE(r2.ok()) << r2.status().message();
      EXPECT_LT((r2->position.cast<double>() - tag).norm(), kExactTol);
      max_hdop_2d = std::fmax(max_hdop_2d, r2->dop.hdop);
      max_vdop_3d = std::fmax(max_vdop_3d, r3->dop.vdop);
      min_vdop_3d = std::fmin(min_vdop_3d, r3->dop.vdop);
      // Knowing the height never makes the horizontal worse.
      EXPECT_LE(r2->dop.hdop, r3->dop.hdop * (1 + 1e-4));
      ++points;
    }
  }
  EXPECT_EQ(points, 35);
  EXPECT_LT(max_err_3d, kExactTol);
  std::printf("paper grid: max 2D hdop %.3f, 3D vdop %.3f..%.3f\n", max_hdop_2d, min_vdop_3d, max_vdop_3d);
  EXPECT_GT(min_vdop_3d, 0.0);
  EXPECT_LT(max_hdop_2d, 3.0);
}

TEST(MultilaterationTest, AnchorGeometryRatios) {
  const auto f = AnalyzeAnchorGeometry(RoomAnchors().data(), 6, false, Scalar(1e-3));
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->centroid.x(), 5.0, 1e-5);
  EXPECT_GT(f->third_axis_ratio, 0.1);
  const auto p = PaperAnchors();
  const auto g = AnalyzeAnchorGeometry(p.data(), p.size(), false, Scalar(1e-3));
  ASSERT_TRUE(g.ok());
  std::printf("paper anchors: spread ratios %.3f %.3f\n", static_cast<double>(g->second_axis_ratio),
              static_cast<double>(g->third_axis_ratio));
}

}  // namespace
}  // namespace uwb
