// TagTracker on synthetic DW3000-like logs in the seed paper's room: accuracy, outliers, NLOS,
// dropouts, sparse anchors, gate recovery. Default FilterSettings unless a test says otherwise.
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>

#include <gtest/gtest.h>

#include "core/estimation/synthetic_scenario_testutil.h"
#include "core/estimation/tag_tracker.h"

namespace uwb {
namespace {

using namespace uwb::testing;  // NOLINT

FilterSettings FixedHeight(double z) {
  FilterSettings fs;
  fs.mode = FilterMode::kFixedHeight;
  fs.fixed_height_m = static_cast<Scalar>(z);
  return fs;
}

ScenarioConfig Walk(double z) {
  ScenarioConfig c;
  c.motion = Motion::kWaypoints;
  c.waypoints = {{1.5, 1.5, z}, {6.0, 1.5, z}, {6.0, 7.0, z}, {1.5, 7.0, z}};
  c.speed_mps = 1.2;
  c.duration_s = 60;
  return c;
}

RunStats RunCase(const FilterSettings& fs, const ScenarioConfig& c, double eval_after_s, double eval_until_s = -1) {
  AnchorTable table;
  FillTable(PaperAnchors(), &table);
  TagTracker tr(&table, fs);
  return RunScenario(&tr, GenerateScenario(c, PaperAnchors()), eval_after_s, eval_until_s);
}

void Print(const char* name, const RunStats& s) {
  std::printf("[ metrics  ] %-28s rms %.3f m  horiz %.3f m  max %.3f m  NEES %.2f  in3sigma %.3f  epochs %zu\n",
              name, s.rms_error_m, s.rms_horizontal_m, s.max_error_m, s.mean_nees, s.frac_within_3sigma, s.epochs);
}

TEST(TagTrackerScenario, StaticTagOnThePaperGrid) {
  const double points[][2] = {{2, 2}, {4, 4}, {6, 6}, {3, 7}, {5, 3}};
  for (const auto& pt : points) {
    ScenarioConfig c;
    c.start_position = {pt[0], pt[1], 0.0};
    c.duration_s = 30;
    c.seed = static_cast<uint32_t>(pt[0] * 10 + pt[1]);
    const RunStats s3 = RunCase(FilterSettings{}, c, 2.0);
    const RunStats s2 = RunCase(FixedHeight(0.0), c, 2.0);
    char name[64];
    std::snprintf(name, sizeof name, "static 3D (%.0f,%.0f)", pt[0], pt[1]);
    Print(name, s3);
    std::snprintf(name, sizeof name, "static 2D (%.0f,%.0f)", pt[0], pt[1]);
    Print(name, s2);
    EXPECT_EQ(s3.non_finite + s2.non_finite, 0u);
    EXPECT_EQ(s3.epochs_without_fix + s2.epochs_without_fix, 0u);
    EXPECT_LT(s3.first_fix_s, 0.2);
    // Defaults are tuned for a walking person (accel 1.5 m/s^2), so a static tag is smoothed less
    // than it could be: precision about the 7 cm range sigma.
    EXPECT_LT(s3.rms_horizontal_m, 0.09) << pt[0] << "," << pt[1];
    EXPECT_LT(s3.rms_error_m, 0.15) << pt[0] << "," << pt[1];  // z is weak: anchors 0.9-3.0 m high
    EXPECT_LT(s2.rms_error_m, 0.09) << pt[0] << "," << pt[1];
    EXPECT_GT(s3.frac_within_3sigma, 0.97);
    EXPECT_GT(s2.frac_within_3sigma, 0.97);
  }
}

TEST(TagTrackerScenario, WalkingTag) {
  const ScenarioConfig c = Walk(1.0);
  const RunStats s3 = RunCase(FilterSettings{}, c, 2.0);
  const RunStats s2 = RunCase(FixedHeight(1.0), c, 2.0);
  Print("walk 3D", s3);
  Print("walk 2D", s2);
  EXPECT_EQ(s3.non_finite + s2.non_finite + s3.epochs_without_fix + s2.epochs_without_fix, 0u);
  EXPECT_LT(s3.rms_horizontal_m, 0.10);
  EXPECT_LT(s3.rms_error_m, 0.20);
  EXPECT_LT(s2.rms_error_m, 0.08);
  EXPECT_LT(s2.max_error_m, 0.35);
}

TEST(TagTrackerScenario, GrossOutliersAreRejectedAndErrorStaysBounded) {
  ScenarioConfig c = Walk(1.0);
  c.outlier_prob = 0.10;
  for (int fixed = 0; fixed < 2; ++fixed) {
    const RunStats s = RunCase(fixed ? FixedHeight(1.0) : FilterSettings{}, c, 2.0);
    Print(fixed ? "walk 2D 10% outliers" : "walk 3D 10% outliers", s);
    EXPECT_GT(s.outliers, 100u);
    EXPECT_LT(static_cast<double>(s.outliers_fused), 0.02 * static_cast<double>(s.outliers));
    EXPECT_EQ(s.non_finite + s.epochs_without_fix, 0u);
    EXPECT_LT(s.rms_horizontal_m, 0.12);
    EXPECT_LT(s.max_error_m, fixed ? 0.5 : 0.8);
  }
}

TEST(TagTrackerScenario, NlosFlaggedRangesAreInflatedOrRejected) {
  ScenarioConfig c = Walk(1.0);
  c.nlos_prob = 0.2;
  const RunStats with = RunCase(FixedHeight(1.0), c, 2.0);
  c.diagnostics = false;
  const RunStats without = RunCase(FixedHeight(1.0), c, 2.0);
  Print("walk 2D 20% NLOS, diag", with);
  Print("walk 2D 20% NLOS, no diag", without);
  std::printf("[ metrics  ] NLOS ranges %zu: rejected %zu, fused inflated %zu, fused %zu\n", with.nlos,
              with.nlos_rejected, with.nlos_inflated, with.nlos_fused);
  EXPECT_GT(with.nlos, 500u);
  EXPECT_EQ(with.nlos_fused, with.nlos_inflated);  // none fused at LOS weight
  EXPECT_GT(with.nlos_rejected, with.nlos / 2);
  EXPECT_LT(with.rms_error_m, 0.10);
  EXPECT_LT(with.rms_error_m, without.rms_error_m);
  EXPECT_EQ(with.non_finite + without.non_finite, 0u);
}

TEST(TagTrackerScenario, TotalDropoutReacquires) {
  for (int fixed = 0; fixed < 2; ++fixed) {
    ScenarioConfig c = Walk(1.0);
    c.duration_s = 30;
    c.silences = {{10.0, 15.0, 0xFFFFFFFFu}};
    AnchorTable table;
    FillTable(PaperAnchors(), &table);
    TagTracker tr(&table, fixed ? FixedHeight(1.0) : FilterSettings{});
    const auto log = GenerateScenario(c, PaperAnchors());
    const RunStats before = RunScenario(&tr, log, 2.0, 10.0);
    EXPECT_EQ(tr.counters().acquisitions, 2u);  // first fix and one re-acquisition after the gap
    TagTracker tr2(&table, fixed ? FixedHeight(1.0) : FilterSettings{});
    const RunStats after = RunScenario(&tr2, log, 15.5);
    Print(fixed ? "dropout 2D, after gap" : "dropout 3D, after gap", after);
    EXPECT_EQ(before.non_finite + after.non_finite, 0u);
    EXPECT_EQ(after.epochs_without_fix, 0u);  // re-acquired within 0.5 s of the anchors returning
    EXPECT_LT(after.rms_horizontal_m, 0.10);
    // 3-D error: z is weak here (anchors 0.9-3.0 m high), and the walk's corners after the gap
    // reach about 0.45 m in z alone.
    EXPECT_LT(after.max_error_m, 0.6);
  }
}

// Only anchors 0 and 2 are heard from 10 s to 30 s (then 1 anchor from 30 s to 35 s).
TEST(TagTrackerScenario, SparseAnchorsGrowCovarianceHonestly) {
  for (int fixed = 0; fixed < 2; ++fixed) {
    for (int moving = 0; moving < 2; ++moving) {
      ScenarioConfig c = moving ? Walk(1.0) : ScenarioConfig{};
      c.start_position = {4, 4, 1.0};
      c.duration_s = 45;
      c.silences = {{10.0, 30.0, 0b11010u}, {30.0, 35.0, 0b11110u}};
      AnchorTable table;
      FillTable(PaperAnchors(), &table);
      TagTracker tr(&table, fixed ? FixedHeight(1.0) : FilterSettings{});
      const auto log = GenerateScenario(c, PaperAnchors());
      size_t i = 0;
      double trace_start = 0, trace_end = 0;
      double sum_in = 0, n = 0, max_sigma = 0;
      bool finite = true;
      for (; i < log.size(); ++i) {
        tr.Update(log[i].obs);
        const double t = static_cast<double>(log[i].obs.t_ns) * 1e-9;
        if (t > 35.0) break;
        if (t < 10.0 || !tr.has_fix()) continue;
        const TrackState s = tr.state();
        finite = finite && s.position.allFinite() && s.position_covariance.allFinite();
        const double tr_p = static_cast<double>(s.position_covariance.trace());
        if (trace_start == 0) trace_start = tr_p;
        trace_end = tr_p;
        max_sigma = std::max(max_sigma, std::sqrt(tr_p));
        const Eigen::Vector3d e = s.position.cast<double>() - log[i].truth_position;
        bool in = true;
        for (int k = 0; k < (fixed ? 2 : 3); ++k) {
          in = in && std::abs(e[k]) <= 3 * std::sqrt(static_cast<double>(s.position_covariance(k, k)));
        }
        sum_in += in;
        ++n;
      }
      EXPECT_TRUE(finite);
      const double frac = sum_in / n;
      std::printf("[ metrics  ] sparse %s %s: in3sigma %.3f  sigma start %.3f end %.3f max %.3f m\n",
                  fixed ? "2D" : "3D", moving ? "walk" : "static", frac, std::sqrt(trace_start),
                  std::sqrt(trace_end), max_sigma);
      EXPECT_GT(frac, 0.85);
      EXPECT_GT(trace_end, trace_start);
      EXPECT_LT(max_sigma, 100.0);  // grows, but does not explode
      // Anchors back: converges again.
      const RunStats back = RunScenario(&tr, {log.begin() + static_cast<long>(i), log.end()}, 38.0);
      Print("sparse, anchors back", back);
      EXPECT_EQ(back.non_finite + back.epochs_without_fix, 0u);
      EXPECT_LT(back.rms_horizontal_m, 0.12);
    }
  }
}

TEST(TagTrackerScenario, GateRecoveryAfterTeleport) {
  for (int fixed = 0; fixed < 2; ++fixed) {
    ScenarioConfig c;
    c.start_position = {2.0, 4.0, 1.0};
    c.duration_s = 25;
    c.teleport_at_s = 12.0;
    c.teleport_offset = {5.0, 0.0, 0.0};
    AnchorTable table;
    FillTable(PaperAnchors(), &table);
    TagTracker tr(&table, fixed ? FixedHeight(1.0) : FilterSettings{});
    const auto log = GenerateScenario(c, PaperAnchors());
    double recovered_at = -1;
    for (const SyntheticRange& r : log) {
      tr.Update(r.obs);
      const double t = static_cast<double>(r.obs.t_ns) * 1e-9;
      if (t < 12.0 || recovered_at >= 0 || !tr.has_fix()) continue;
      if ((tr.state().position.cast<double>() - r.truth_position).head<2>().norm() < 0.2) recovered_at = t;
    }
    std::printf("[ metrics  ] teleport 5 m %s: back within 0.2 m after %.2f s, acquisitions %u\n",
                fixed ? "2D" : "3D", recovered_at - 12.0, tr.counters().acquisitions);
    ASSERT_GE(recovered_at, 12.0);
    EXPECT_LT(recovered_at - 12.0, 3.0);
    EXPECT_LT((tr.state().position.cast<double>() - log.back().truth_position).head<2>().norm(), 0.25);
  }
}

// The ceiling-mounted anchors 0x02..0x05 cannot tell a tag from its mirror image across their plane;
// only the low anchor 0x06 can. A track that sits on the mirror image fuses the four ceiling ranges
// and rejects 0x06 every epoch, so gate recovery (rejections > fusions) never fires; the
// persistent-rejection check must re-acquire from a multilateration fix that explains all five.
TEST(TagTrackerScenario, PersistentlyRejectedAnchorBreaksAMirrorLock) {
  const std::vector<Eigen::Vector3d> anchors = PaperAnchors();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int i = 0; i < 4; ++i) centroid += anchors[i] / 4;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 4; ++i) scatter += (anchors[i] - centroid) * (anchors[i] - centroid).transpose();
  const Eigen::Vector3d normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors().col(0);
  const Eigen::Vector3d truth(4.0, 4.5, 1.2);
  const Eigen::Vector3d mirror = truth - 2 * (truth - centroid).dot(normal) * normal;
  ASSERT_GT(mirror.z(), 4.0);
  ScenarioConfig c;
  c.start_position = mirror;
  c.duration_s = 20;
  c.teleport_at_s = 8.0;
  c.teleport_offset = truth - mirror;
  AnchorTable table;
  FillTable(anchors, &table);
  TagTracker tr(&table, FilterSettings{});
  const auto log = GenerateScenario(c, anchors);
  double locked_until = -1, recovered_at = -1;
  for (const SyntheticRange& r : log) {
    tr.Update(r.obs);
    const double t = static_cast<double>(r.obs.t_ns) * 1e-9;
    if (t < 8.0 || !tr.has_fix()) continue;
    const double err = (tr.state().position.cast<double>() - r.truth_position).norm();
    if (recovered_at < 0 && err > 2.0) locked_until = t;
    if (recovered_at < 0 && err < 0.2) recovered_at = t;
  }
  std::printf("[ metrics  ] mirror lock: held until %.2f s, within 0.2 m after %.2f s, acquisitions %u\n",
              locked_until - 8.0, recovered_at - 8.0, tr.counters().acquisitions);
  // The lock is real (gate recovery alone does not break it within a second) ...
  EXPECT_GT(locked_until - 8.0, 1.0);
  // ... and the persistent-rejection check breaks it.
  ASSERT_GE(recovered_at, 8.0);
  EXPECT_LT(recovered_at - 8.0, Scalar(kPersistentRejectionWindows) * FilterSettings{}.gate_recovery_s + 1.0);
  EXPECT_LT((tr.state().position.cast<double>() - log.back().truth_position).norm(), 0.2);
}

}  // namespace
}  // namespace uwb
