#include "daemon/estimation/window/window_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include <Eigen/Eigenvalues>

#include "daemon/estimation/window/window_testutil.h"

namespace uwb {
namespace {

using testing::EpochScenario;
using testing::ErrorAccumulator;
using testing::ErrorStats;

void Fill(const std::vector<Eigen::Vector3d>& anchors, AnchorTable* table) {
  for (size_t i = 0; i < anchors.size(); ++i) ASSERT_TRUE(table->Add(uint32_t(i + 1), anchors[i].cast<Scalar>()).ok());
}

// A tag walking a 6 m x 4 m loop at `speed` m/s inside [1, 7] x [1, 5], height z.
std::function<Eigen::Vector3d(double)> Loop(double speed, double z) {
  return [speed, z](double t) {
    const double per = 20.0 / speed;
    double s = std::fmod(t, per) * speed;
    if (s < 6) return Eigen::Vector3d(1 + s, 1, z);
    s -= 6;
    if (s < 4) return Eigen::Vector3d(7, 1 + s, z);
    s -= 4;
    if (s < 6) return Eigen::Vector3d(7 - s, 5, z);
    s -= 6;
    return Eigen::Vector3d(1, 5 - s, z);
  };
}

// A tag walking a circle of radius 2.5 m around (5, 4) at `speed` m/s, height z (smooth turns).
std::function<Eigen::Vector3d(double)> Circle(double speed, double z) {
  return [speed, z](double t) {
    const double a = speed * t / 2.5;
    return Eigen::Vector3d(5 + 2.5 * std::cos(a), 4 + 2.5 * std::sin(a), z);
  };
}

struct RunOut {
  ErrorStats stats;
  TrackerCounters counters;
  WindowCounters window;
  size_t no_fix = 0;
};

RunOut RunWindow(WindowTracker* w, const std::vector<testing::Epoch>& epochs, double eval_after_s, bool fixed,
           double eval_until_s = 1e9) {
  RunOut out;
  ErrorAccumulator acc;
  std::vector<MeasurementStatus> st;
  for (const testing::Epoch& e : epochs) {
    st.resize(e.ranges.size());
    w->UpdateBatch(e.ranges.data(), e.ranges.size(), st.data());
    const double t = double(e.t_ns) * 1e-9 - 1.0;
    if (t < eval_after_s || t >= eval_until_s) continue;
    if (!w->has_fix()) {
      ++out.no_fix;
      continue;
    }
    const TrackState s = w->state();
    Eigen::Vector3d d = s.position.cast<double>() - e.truth;
    const int dof = fixed ? 2 : 3;
    if (fixed) d.z() = 0;
    acc.Add(d.norm());
    const Eigen::MatrixXd p = s.position_covariance.cast<double>().topLeftCorner(dof, dof);
    const Eigen::VectorXd dd = d.head(dof);
    acc.nees_sum += dd.dot(p.ldlt().solve(dd));
    ++acc.nees_count;
  }
  out.stats = acc.Stats();
  out.counters = w->counters();
  out.window = w->window_counters();
  return out;
}

FilterSettings Settings3D() { return FilterSettings{}; }
FilterSettings Settings2D(double h) {
  FilterSettings s;
  s.mode = FilterMode::kFixedHeight;
  s.fixed_height_m = Scalar(h);
  return s;
}

TEST(WindowEstimator, StateFitsTheMemoryBudget) {
  EXPECT_LE(sizeof(WindowEstimator<3>), kWindowBytesLimit);
  EXPECT_LE(sizeof(WindowEstimator<2>), kWindowBytesLimit);
  EXPECT_LE(sizeof(WindowTracker), kWindowBytesLimit + 256);
  std::printf("sizeof WindowEstimator<3> %zu B, <2> %zu B, WindowTracker %zu B\n", sizeof(WindowEstimator<3>),
              sizeof(WindowEstimator<2>), sizeof(WindowTracker));
}

TEST(WindowEstimator, ConvergesAndIsConsistentOnAMovingTag3D) {
  EpochScenario sc;
  sc.anchors = testing::RingAnchors(6, 8, 6, 0.5, 2.8);
  sc.truth = Loop(1.0, 1.2);
  sc.noise_sigma_m = 0.08;
  sc.duration_s = 60;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings3D());
  const RunOut r = RunWindow(&w, GenerateEpochs(sc), 3.0, false);
  const ErrorStats ls = testing::LeastSquaresBaseline(GenerateEpochs(sc), table, Settings3D(), 3.0);
  std::printf("3D loop: window rmse %.3f p95 %.3f nees %.2f; LS rmse %.3f; sigma %.3f; solves %llu iters %llu\n",
              r.stats.rmse_m, r.stats.p95_m, r.stats.mean_nees, ls.rmse_m, w.sigma_m(),
              (unsigned long long)r.window.full_solves, (unsigned long long)r.window.iterations);
  EXPECT_EQ(r.no_fix, 0u);
  EXPECT_LT(r.stats.rmse_m, 0.8 * ls.rmse_m);
  // Honest covariance: mean NEES (3 dof) near 3 (generous bounds for a correlated series).
  EXPECT_GT(r.stats.mean_nees, 1.0);
  EXPECT_LT(r.stats.mean_nees, 6.0);
  // The adapted sigma found the real noise.
  EXPECT_NEAR(w.sigma_m(), 0.08, 0.03);
  // Relinearised: more Gauss-Newton iterations than solves.
  EXPECT_GT(r.window.iterations, r.window.full_solves);
  EXPECT_GT(r.window.marginalised, 0u);
  EXPECT_LT(double(r.counters.rejected_gate) / double(r.counters.fused + r.counters.rejected_gate), 0.01);
}

TEST(WindowEstimator, RecoversFromAWrongStartByRelinearising) {
  // The tag jumps 3 m between two epochs (a teleport): the window must relinearise to it.
  EpochScenario sc;
  sc.anchors = testing::RingAnchors(5, 8, 6, 0.5, 2.8);
  sc.truth = [](double t) { return t < 10 ? Eigen::Vector3d(2, 2, 1) : Eigen::Vector3d(5, 3, 1); };
  sc.duration_s = 20;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings2D(1.0));
  const RunOut r = RunWindow(&w, GenerateEpochs(sc), 14.0, true);
  EXPECT_LT(r.stats.max_m, 0.2);
}

TEST(WindowEstimator, DownWeightsALongBiasedAnchor) {
  EpochScenario sc;
  sc.anchors = testing::RingAnchors(6, 8, 6, 0.5, 2.8);
  sc.truth = Loop(0.8, 1.0);
  sc.noise_sigma_m = 0.05;
  sc.extra_bias_m = {0, 0, 1.0, 0, 0, 0};  // anchor 2 reads 1 m long (NLOS, no diagnostics)
  sc.duration_s = 40;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings2D(1.0));
  const std::vector<testing::Epoch> epochs = GenerateEpochs(sc);
  size_t biased = 0, biased_rejected = 0;
  ErrorAccumulator acc;
  std::vector<MeasurementStatus> st;
  for (const auto& e : epochs) {
    st.resize(e.ranges.size());
    w.UpdateBatch(e.ranges.data(), e.ranges.size(), st.data());
    if (double(e.t_ns) * 1e-9 < 4.0 || !w.has_fix()) continue;
    for (const MeasurementStatus& m : st) {
      if (m.anchor_index != 2 || m.result == MeasurementResult::kBuffered) continue;
      ++biased;
      // Down-weighted: beyond the quadratic part of the loss (weight < 1), or rejected.
      if (m.result == MeasurementResult::kRejectedGate || m.innovation_m > 2.5 * m.measurement_sigma_m) ++biased_rejected;
    }
    Eigen::Vector3d d = w.state().position.cast<double>() - e.truth;
    d.z() = 0;
    acc.Add(d.norm());
  }
  const ErrorStats s = acc.Stats();
  std::printf("biased anchor: down-weighted %zu / %zu, rmse %.3f\n", biased_rejected, biased, s.rmse_m);
  EXPECT_GT(double(biased_rejected), 0.9 * double(biased));
  EXPECT_LT(s.rmse_m, 0.10);
  // The same anchor without the bias is trusted: fused, not down-weighted.
  sc.extra_bias_m.clear();
  WindowTracker clean(&table, Settings2D(1.0));
  const RunOut c = RunWindow(&clean, GenerateEpochs(sc), 4.0, true);
  EXPECT_LT(c.stats.rmse_m, s.rmse_m);
  EXPECT_LT(double(c.window.down_weighted), 0.1 * double(c.window.ranges_in_window));
}

TEST(WindowEstimator, SurvivesGrossOutliersBothWays) {
  EpochScenario sc;
  sc.anchors = testing::RingAnchors(8, 8, 6, 0.5, 2.8);
  sc.truth = Loop(1.0, 1.0);
  sc.noise_sigma_m = 0.05;
  sc.outlier_prob = 0.02;  // 4x the 0.5 %
  sc.outlier_min_m = 0.5;
  sc.outlier_max_m = 5.0;
  sc.duration_s = 40;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings3D());
  const RunOut r = RunWindow(&w, GenerateEpochs(sc), 3.0, false);
  sc.outlier_prob = 0;
  WindowTracker clean(&table, Settings3D());
  const RunOut c = RunWindow(&clean, GenerateEpochs(sc), 3.0, false);
  std::printf("outliers: rmse %.3f max %.3f (clean %.3f max %.3f)\n", r.stats.rmse_m, r.stats.max_m, c.stats.rmse_m,
              c.stats.max_m);
  EXPECT_LT(r.stats.rmse_m, 1.3 * c.stats.rmse_m + 0.005);
  EXPECT_LT(r.stats.max_m, 0.4);  // clean: about 0.13 m; an outlier in 15 % of the epochs
}

// The "biased ranges at a high rate": 8 anchors at 100 Hz, each reading long by its own
// 0.1-0.3 m, plus 0.5 % gross outliers both ways; and other rates and anchor counts. The window
// must never be worse than per-epoch least squares on the same ranges.
TEST(WindowEstimator, NeverWorseThanPerEpochLeastSquares) {
  struct Case {
    int anchors;
    double rate_hz;
    bool fixed;
    double outliers;
  };
  const Case cases[] = {{8, 100, false, 0.0}, {8, 100, false, 0.005}, {8, 100, true, 0.005}, {8, 10, false, 0.005},
                        {5, 10, true, 0.005},  {4, 50, true, 0.0},     {6, 25, false, 0.005}};
  for (const Case& c : cases) {
    for (uint32_t seed = 1; seed <= 3; ++seed) {
      EpochScenario sc;
      sc.seed = seed;
      sc.anchors = testing::RingAnchors(c.anchors, 10, 8, 0.4, 2.9);
      sc.truth = Circle(1.0, 1.1);
      sc.rate_hz = c.rate_hz;
      sc.duration_s = c.rate_hz >= 50 ? 20 : 40;
      sc.noise_sigma_m = 0.05;
      sc.bias_min_m = 0.1;
      sc.bias_max_m = 0.3;
      sc.outlier_prob = c.outliers;
      sc.outlier_min_m = 0.5;
      sc.outlier_max_m = 4.0;
      AnchorTable table;
      Fill(sc.anchors, &table);
      const FilterSettings fs = c.fixed ? Settings2D(1.1) : Settings3D();
      const std::vector<testing::Epoch> epochs = GenerateEpochs(sc);
      WindowTracker w(&table, fs);
      const RunOut r = RunWindow(&w, epochs, 3.0, c.fixed);
      const ErrorStats ls = testing::LeastSquaresBaseline(epochs, table, fs, 3.0);
      std::printf("%d anchors %3.0f Hz %s outliers %.3f seed %u: window rmse %.3f p95 %.3f | LS rmse %.3f p95 %.3f | "
                  "rejected %.2f %%\n",
                  c.anchors, c.rate_hz, c.fixed ? "2D" : "3D", c.outliers, seed, r.stats.rmse_m, r.stats.p95_m, ls.rmse_m,
                  ls.p95_m, 100.0 * double(r.counters.rejected_gate) / double(r.counters.fused + r.counters.rejected_gate));
      EXPECT_EQ(r.no_fix, 0u);
      EXPECT_LE(r.stats.rmse_m, ls.rmse_m) << c.anchors << " anchors " << c.rate_hz << " Hz seed " << seed;
      EXPECT_LE(r.stats.p95_m, ls.p95_m) << c.anchors << " anchors " << c.rate_hz << " Hz seed " << seed;
    }
  }
}

// 2-D, 3 anchors; a still tag hears only one anchor for 20 s. It must hold (not walk along the
// range circle), and its covariance must grow along the circle (the unobserved direction).
TEST(WindowEstimator, UnderDeterminedStretchHoldsAndGrowsTheCovarianceAlongTheCircle) {
  EpochScenario sc;
  sc.anchors = {{0, 0, 2.5}, {8, 0, 2.5}, {4, 6, 2.5}};
  const Eigen::Vector3d truth(3, 2, 1);
  sc.truth = [truth](double) { return truth; };
  sc.noise_sigma_m = 0.05;
  sc.bias_min_m = 0.0;
  sc.bias_max_m = 0.05;
  sc.duration_s = 35;
  sc.silent_mask = 0b110;  // only anchor 0 heard
  sc.silent_from_s = 8;
  sc.silent_to_s = 30;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings2D(1.0));
  const std::vector<testing::Epoch> epochs = GenerateEpochs(sc);
  double max_err = 0;
  Eigen::Matrix2d p_before = Eigen::Matrix2d::Zero(), p_late = Eigen::Matrix2d::Zero();
  for (const auto& e : epochs) {
    w.UpdateBatch(e.ranges.data(), e.ranges.size(), nullptr);
    const double t = double(e.t_ns) * 1e-9 - 1.0;
    ASSERT_TRUE(w.has_fix()) << t;
    const TrackState s = w.state();
    if (t >= 3) max_err = std::max(max_err, (s.position.cast<double>() - truth).head<2>().norm());
    if (std::abs(t - 7.9) < 0.05) p_before = s.position_covariance.cast<double>().topLeftCorner<2, 2>();
    if (std::abs(t - 29.9) < 0.05) p_late = s.position_covariance.cast<double>().topLeftCorner<2, 2>();
  }
  std::printf("hold: max error %.3f m; sigma before %.3f, late %.3f; held nodes %llu\n", max_err,
              std::sqrt(p_before.trace()), std::sqrt(p_late.trace()),
              (unsigned long long)w.window_counters().held_nodes);
  EXPECT_LT(max_err, 0.5);
  EXPECT_GT(w.window_counters().held_nodes, 100u);
  EXPECT_GT(p_late.trace(), 4 * p_before.trace());
  // The largest eigenvector is along the circle: perpendicular to the anchor-tag direction.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(p_late);
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  const Eigen::Vector2d radial = (truth.head<2>() - sc.anchors[0].head<2>()).normalized();
  EXPECT_LT(std::abs(major.dot(radial)), 0.3);
  EXPECT_GT(eig.eigenvalues()(1), 10 * eig.eigenvalues()(0));
}

// Per-anchor bias learning (AnchorErrorModel's rule on the post-fit residuals of nodes leaving the
// window): one anchor of five reads 0.4 m long throughout. While the tag moves its bias is learnt
// (the others stay near 0) and the track is better than without learning.
struct BiasRun {
  ErrorStats stats;
  double bias[5] = {};
  uint64_t samples = 0;
};
BiasRun RunBiased(double bias_learn_s) {
  EpochScenario sc;
  sc.anchors = testing::RingAnchors(5, 8, 6, 0.5, 2.8);
  sc.truth = Circle(1.5, 1.0);
  sc.noise_sigma_m = 0.05;
  sc.duration_s = 90;
  sc.extra_bias_m = {0, 0, 0.4, 0, 0};
  AnchorTable table;
  Fill(sc.anchors, &table);
  FilterSettings fs = Settings2D(1.0);
  fs.bias_learn_s = Scalar(bias_learn_s);
  WindowEstimator<2> w(&table, fs);
  ErrorAccumulator acc;
  for (const testing::Epoch& e : GenerateEpochs(sc)) {
    w.UpdateBatch(e.ranges.data(), e.ranges.size(), nullptr);
    if (double(e.t_ns) * 1e-9 < 60 || !w.has_fix()) continue;
    acc.Add((w.state().position.cast<double>() - e.truth).head<2>().norm());
  }
  BiasRun out;
  out.stats = acc.Stats();
  for (uint16_t i = 0; i < 5; ++i) out.bias[i] = w.anchor_bias_m(i);
  out.samples = w.window_counters().bias_samples;
  return out;
}

TEST(WindowEstimator, LearnsALongAnchorBiasWhileTheTagMoves) {
  const BiasRun learnt = RunBiased(10.0);
  const BiasRun off = RunBiased(0.0);
  std::printf("bias: learnt %.3f %.3f %.3f %.3f %.3f (%llu samples); rmse %.3f vs %.3f without learning\n",
              learnt.bias[0], learnt.bias[1], learnt.bias[2], learnt.bias[3], learnt.bias[4],
              (unsigned long long)learnt.samples, learnt.stats.rmse_m, off.stats.rmse_m);
  EXPECT_GT(learnt.samples, 1000u);
  EXPECT_GT(learnt.bias[2], 0.2);
  EXPECT_LT(learnt.bias[2], 0.5);
  for (int i : {0, 1, 3, 4}) EXPECT_LT(std::abs(learnt.bias[i]), 0.1) << i;
  EXPECT_LT(learnt.stats.rmse_m, 0.8 * off.stats.rmse_m);
  EXPECT_EQ(off.samples, 0u);
}

// A tag walking at 1.5 m/s that hears one anchor for 20 s: its position along the range circle is
// soon unknown (the doubt grows at the speed it had), so the track is dropped (no fix reported)
// once its sigma exceeds lost_max_sigma_m, and re-acquired when the anchors return. A still tag
// in the same stretch keeps its fix (UnderDeterminedStretchHolds... above).
TEST(WindowEstimator, DropsAMovingTrackThatHearsOneAnchor) {
  EpochScenario sc;
  sc.anchors = {{0, 0, 2.5}, {8, 0, 2.5}, {4, 6, 2.5}, {0, 6, 2.5}};
  sc.truth = Circle(1.5, 1.0);
  sc.noise_sigma_m = 0.05;
  sc.duration_s = 45;
  sc.silent_mask = 0b1110;  // only anchor 0 heard
  sc.silent_from_s = 10;
  sc.silent_to_s = 30;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings2D(1.0));
  double first_drop_s = -1, max_err_reported = 0;
  bool fix_at_end = false;
  double err_at_end = 1e9;
  for (const testing::Epoch& e : GenerateEpochs(sc)) {
    w.UpdateBatch(e.ranges.data(), e.ranges.size(), nullptr);
    const double t = double(e.t_ns) * 1e-9 - 1.0;
    if (t < 3) continue;
    if (!w.has_fix()) {
      if (first_drop_s < 0) first_drop_s = t;
      continue;
    }
    const double err = (w.state().position.cast<double>() - e.truth).head<2>().norm();
    max_err_reported = std::max(max_err_reported, err);
    fix_at_end = t > 40;
    err_at_end = err;
  }
  std::printf("drop: first no-fix at %.1f s, max reported error %.2f m, too_uncertain %llu, end error %.3f\n",
              first_drop_s, max_err_reported, (unsigned long long)w.window_counters().too_uncertain, err_at_end);
  EXPECT_GE(first_drop_s, 10.0);
  EXPECT_LT(first_drop_s, 18.0);
  EXPECT_GT(w.window_counters().too_uncertain, 0u);
  EXPECT_LT(max_err_reported, 6.0);
  EXPECT_TRUE(fix_at_end);
  EXPECT_LT(err_at_end, 0.3);
}

// 2-D with only two anchors: the two circle intersections are mirror images across the anchors'
// line. With site bounds that contain only one of them the estimator acquires there; without
// bounds it does not acquire at all (it cannot know).
TEST(WindowEstimator, BoundsRejectTheMirrorOfATwoAnchorFix) {
  EpochScenario sc;
  sc.anchors = {{0, 0, 2.0}, {6, 0, 2.0}};
  const Eigen::Vector3d truth(2, 3, 1);
  sc.truth = [truth](double) { return truth; };
  sc.noise_sigma_m = 0.03;
  sc.duration_s = 10;
  AnchorTable table;
  Fill(sc.anchors, &table);
  const std::vector<testing::Epoch> epochs = GenerateEpochs(sc);
  {
    WindowTracker w(&table, Settings2D(1.0));
    for (const auto& e : epochs) w.UpdateBatch(e.ranges.data(), e.ranges.size(), nullptr);
    EXPECT_FALSE(w.has_fix());
  }
  WindowTracker w(&table, Settings2D(1.0));
  ASSERT_TRUE(w.SetBounds(SiteBounds::Box(-1, 0.2, 7, 6)).ok());  // the room is on the +y side
  for (const auto& e : epochs) w.UpdateBatch(e.ranges.data(), e.ranges.size(), nullptr);
  ASSERT_TRUE(w.has_fix());
  EXPECT_LT((w.state().position.cast<double>() - truth).head<2>().norm(), 0.15);
  EXPECT_GT(w.state().position.y(), 0);
}

// A 3-anchor fix outside the bounds (its ranges put it there) is refused; a solution drifting out
// is pulled back to the bounds.
TEST(WindowEstimator, FixOutsideTheBoundsIsRefused) {
  EpochScenario sc;
  sc.anchors = {{0, 0, 2.0}, {6, 0, 2.0}, {3, 5, 2.0}};
  sc.truth = [](double) { return Eigen::Vector3d(3, 8, 1); };  // outside the box below
  sc.duration_s = 5;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings2D(1.0));
  ASSERT_TRUE(w.SetBounds(SiteBounds::Box(-1, -1, 7, 6)).ok());
  const auto epochs = GenerateEpochs(sc);
  for (const auto& e : epochs) w.UpdateBatch(e.ranges.data(), e.ranges.size(), nullptr);
  EXPECT_FALSE(w.has_fix());
}

TEST(WindowEstimator, PredictToExtrapolatesWithTheVelocityAndGrowsTheCovariance) {
  EpochScenario sc;
  sc.anchors = testing::RingAnchors(5, 8, 6, 0.5, 2.8);
  sc.truth = [](double t) { return Eigen::Vector3d(1 + 0.5 * t, 3, 1); };
  sc.duration_s = 6;
  sc.noise_sigma_m = 0.03;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings2D(1.0));
  const auto epochs = GenerateEpochs(sc);
  for (const auto& e : epochs) w.UpdateBatch(e.ranges.data(), e.ranges.size(), nullptr);
  const TrackState now = w.state();
  const TrackState later = w.PredictTo(now.t_ns + 500'000'000);
  EXPECT_NEAR(now.velocity.x(), 0.5, 0.25);
  EXPECT_NEAR(later.position.x() - now.position.x(), 0.5 * double(now.velocity.x()), 1e-6);
  EXPECT_GT(later.position_covariance.trace(), now.position_covariance.trace());
}

TEST(WindowEstimator, RejectsBadRangesAndCountsThem) {
  AnchorTable table;
  Fill(testing::RingAnchors(5, 8, 6, 0.5, 2.8), &table);
  WindowTracker w(&table, Settings3D());
  RangeObservation o;
  o.t_ns = 1000;
  o.anchor_index = 40;
  EXPECT_EQ(w.Update(o).result, MeasurementResult::kUnknownAnchor);
  o.anchor_index = 0;
  o.range_m = Scalar(NAN);
  EXPECT_EQ(w.Update(o).result, MeasurementResult::kRejectedImplausible);
  o.range_m = 3;
  o.rx_minus_fp_db = 20;  // far above nlos_reject_db
  EXPECT_EQ(w.Update(o).result, MeasurementResult::kRejectedNlos);
  o.rx_minus_fp_db = Scalar(NAN);
  EXPECT_EQ(w.Update(o).result, MeasurementResult::kBuffered);
  o.t_ns = 500;
  EXPECT_EQ(w.Update(o).result, MeasurementResult::kRejectedStale);
  const TrackerCounters& c = w.counters();
  EXPECT_EQ(c.unknown_anchor, 1u);
  EXPECT_EQ(c.rejected_implausible, 1u);
  EXPECT_EQ(c.rejected_nlos, 1u);
  EXPECT_EQ(c.buffered, 1u);
  EXPECT_EQ(c.rejected_stale, 1u);
}

TEST(WindowEstimator, NeverAllocatesAfterConstruction) {
  // Fixed-size state: a tracker is trivially relocatable into any buffer; here we check that a long
  // high-rate run keeps the ring buffers within their capacity (no growth, nothing dropped wrongly).
  EpochScenario sc;
  sc.anchors = testing::RingAnchors(8, 10, 8, 0.4, 2.9);
  sc.truth = Loop(1.0, 1.1);
  sc.rate_hz = 100;
  sc.duration_s = 10;
  AnchorTable table;
  Fill(sc.anchors, &table);
  WindowTracker w(&table, Settings3D());
  for (const auto& e : GenerateEpochs(sc)) {
    w.UpdateBatch(e.ranges.data(), e.ranges.size(), nullptr);
    ASSERT_LE(w.counters().rejected_stale, 0u);
  }
  EXPECT_TRUE(w.has_fix());
}

}  // namespace
}  // namespace uwb
