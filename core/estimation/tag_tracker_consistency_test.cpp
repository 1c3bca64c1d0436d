// Monte-Carlo consistency: the truth follows the filter's own model (constant velocity + white
// acceleration), ranges carry Gaussian noise of the filter's sigma; the run-averaged position NEES at
// each epoch must sit inside its chi-square 95 % bounds (for about 95 % of the epochs), and its overall
// mean near the dof.
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "core/estimation/synthetic_scenario_testutil.h"
#include "core/estimation/tag_tracker.h"

namespace uwb {
namespace {

using namespace uwb::testing;  // NOLINT

void CheckConsistency(bool fixed_height) {
  constexpr int kRuns = 60;
  const double accel = 0.5, sigma = 0.07;
  FilterSettings fs;
  fs.accel_noise_mps2 = static_cast<Scalar>(accel);
  fs.range_sigma_m = static_cast<Scalar>(sigma);
  fs.init_velocity_sigma_mps = Scalar(0.3);
  if (fixed_height) {
    fs.mode = FilterMode::kFixedHeight;
    fs.fixed_height_m = Scalar(1.0);
  }
  const int dof = fixed_height ? 2 : 3;
  std::vector<double> sum;  // per epoch (end of each 5-anchor round), over runs
  std::vector<int> count;
  AnchorTable table;
  FillTable(PaperAnchors(), &table);
  for (int run = 0; run < kRuns; ++run) {
    ScenarioConfig c;
    c.seed = 1000 + static_cast<uint32_t>(run);
    c.motion = Motion::kWhiteNoiseAccel;
    c.accel_sigma_mps2 = accel;
    c.start_velocity_sigma_mps = 0.3;
    c.start_position = {4.0, 4.0, 1.0};
    c.planar = fixed_height;
    c.range_sigma_m = sigma;
    c.duration_s = 12;
    c.diagnostics = false;
    const auto log = GenerateScenario(c, PaperAnchors());
    TagTracker tr(&table, fs);
    for (size_t i = 0; i < log.size(); ++i) {
      tr.Update(log[i].obs);
      if (i % 5 != 4 || !tr.has_fix()) continue;
      const size_t epoch = i / 5;
      if (sum.size() <= epoch) {
        sum.resize(epoch + 1, 0.0);
        count.resize(epoch + 1, 0);
      }
      sum[epoch] += PositionNees(tr.state(), log[i].truth_position, fixed_height);
      ++count[epoch];
    }
  }
  double lo, hi;
  ChiSquareMeanBounds95(dof, kRuns, &lo, &hi);
  int inside = 0, epochs = 0;
  double total = 0;
  for (size_t e = 5; e < sum.size(); ++e) {  // skip the first half second (acquisition)
    if (count[e] != kRuns) continue;
    const double mean = sum[e] / kRuns;
    inside += mean >= lo && mean <= hi;
    total += mean;
    ++epochs;
  }
  const double frac = static_cast<double>(inside) / epochs;
  const double overall = total / epochs;
  std::printf("[ metrics  ] NEES %s: mean %.3f (dof %d), %.1f %% of %d epochs inside [%.3f, %.3f]\n",
              fixed_height ? "2D" : "3D", overall, dof, 100 * frac, epochs, lo, hi);
  ASSERT_GT(epochs, 100);
  EXPECT_GT(frac, 0.85);
  EXPECT_GT(overall, 0.8 * dof);
  EXPECT_LT(overall, 1.2 * dof);
}

TEST(TagTrackerConsistency, MonteCarloNees3D) { CheckConsistency(false); }
TEST(TagTrackerConsistency, MonteCarloNeesFixedHeight) { CheckConsistency(true); }

}  // namespace
}  // namespace uwb
