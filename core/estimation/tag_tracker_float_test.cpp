// The tracker built as on a board: Scalar = float, -fno-exceptions -fno-rtti, Eigen without malloc
// (this executable links uwb_core_mcu). A reduced static-tag and walking-tag scenario.
#include <type_traits>

#include <gtest/gtest.h>

#include "core/estimation/synthetic_scenario_testutil.h"
#include "core/estimation/tag_tracker.h"

namespace uwb {
namespace {

using namespace uwb::testing;  // NOLINT

static_assert(std::is_same_v<Scalar, float>, "this test must build against uwb_core_mcu");

RunStats RunFloat(bool fixed, const ScenarioConfig& c) {
  AnchorTable table;
  FillTable(PaperAnchors(), &table);
  FilterSettings fs;
  if (fixed) {
    fs.mode = FilterMode::kFixedHeight;
    fs.fixed_height_m = static_cast<Scalar>(c.start_position.z());
  }
  TagTracker tr(&table, fs);
  return RunScenario(&tr, GenerateScenario(c, PaperAnchors()), 2.0);
}

TEST(TagTrackerFloat, StaticTag) {
  ScenarioConfig c;
  c.start_position = {4.0, 4.0, 0.0};
  c.duration_s = 20;
  c.outlier_prob = 0.05;
  for (int fixed = 0; fixed < 2; ++fixed) {
    const RunStats s = RunFloat(fixed, c);
    std::printf("[ metrics  ] float static %s: rms %.3f m horiz %.3f m in3sigma %.3f\n", fixed ? "2D" : "3D",
                s.rms_error_m, s.rms_horizontal_m, s.frac_within_3sigma);
    EXPECT_EQ(s.non_finite + s.epochs_without_fix, 0u);
    EXPECT_LT(s.rms_horizontal_m, 0.09);
    EXPECT_LT(s.rms_error_m, 0.15);
    EXPECT_GT(s.frac_within_3sigma, 0.97);
  }
}

TEST(TagTrackerFloat, WalkingTagWithDropout) {
  ScenarioConfig c;
  c.motion = Motion::kWaypoints;
  c.waypoints = {{1.5, 1.5, 1.0}, {6.0, 1.5, 1.0}, {6.0, 7.0, 1.0}, {1.5, 7.0, 1.0}};
  c.start_position = {1.5, 1.5, 1.0};
  c.duration_s = 30;
  c.silences = {{10, 12, 0xFFFFFFFFu}};
  const RunStats s = RunFloat(true, c);
  EXPECT_EQ(s.non_finite, 0u);
  EXPECT_LT(s.epochs_without_fix, 20u);  // re-acquires right after the gap
  EXPECT_LT(s.rms_horizontal_m, 0.10);
}

}  // namespace
}  // namespace uwb
