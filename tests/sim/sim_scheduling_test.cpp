// Per-tag scheduling end to end (issue 12): the real firmware boards in the simulator and the real
// gateway core (over a real SQLite file) in lockstep (tests/support/gateway_cosim.h). A tag walks
// the length of a long hall whose anchors line both walls; the gateway chooses its anchor set from
// its server estimate and moves it along as the tag walks, and the tag keeps its position updates.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "tests/sim/sim_test_util.h"
#include "tests/support/gateway_cosim.h"

namespace uwb::testing {
namespace {

// A 60 m x 8 m hall: anchors every `spacing` m along both long walls at alternating heights, a
// walking tag from the west end to the east end and a still one in the middle.
std::string HallScenario(uint64_t seed, double spacing) {
  std::string s = "[site]\nname = \"long-hall\"\nsize_m = [60.0, 8.0, 4.0]\n[sim]\nseed = " +
                  std::to_string(seed) + "\n";
  int id = 0x100;
  for (double x = 1.0; x < 60.0; x += spacing) {
    for (double y : {0.3, 7.7}) {
      char a[160];
      std::snprintf(a, sizeof a, "[[anchors]]\nid = %d\nposition = [%.2f, %.2f, %.2f]\n", id, x + (y > 4 ? spacing / 2 : 0),
                    y, (id % 2) != 0 ? 3.0 : 2.4);
      s += a;
      ++id;
    }
  }
  s += "[[tags]]\nid = 1\nmotion = \"waypoints\"\nheight_m = 1.0\npoints = [[3.0, 4.0], [57.0, 4.5]]\n"
       "speed_mps = 1.2\nloop = false\n";
  s += "[[tags]]\nid = 2\nmotion = \"static\"\nposition = [30.0, 2.0, 1.0]\n";
  return s;
}

struct Gap {
  double longest_s = 0;
  double at_s = 0;
};

// The longest time between fixes after the first, over the intervals that end in a fix of a moving
// tag (moving: true speed above 0.05 m/s), or over all intervals and the tail up to `until_s`.
Gap LongestGap(const CosimTagTrack& t, double until_s, bool moving_only) {
  Gap g;
  for (size_t i = 1; i < t.fix_t_ns.size(); ++i) {
    if (moving_only && t.moving[i] == 0) continue;
    const double d = double(t.fix_t_ns[i] - t.fix_t_ns[i - 1]) * 1e-9;
    if (d > g.longest_s) g = {d, double(t.fix_t_ns[i - 1]) * 1e-9};
  }
  if (!moving_only && !t.fix_t_ns.empty()) {
    const double tail = until_s - double(t.fix_t_ns.back()) * 1e-9;
    if (tail > g.longest_s) g = {tail, double(t.fix_t_ns.back()) * 1e-9};
  }
  return g;
}

class SimScheduling : public ::testing::TestWithParam<uint64_t> {};

TEST_P(SimScheduling, WalkingTagChangesAnchorSetWithoutGaps) {
  const uint64_t seed = GetParam();
  const std::string dir = std::filesystem::temp_directory_path() / ("uwb-sched-e2e-" + std::to_string(seed) + "-" +
                                                                    std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  CosimOptions o;
  o.state_dir = dir;
  o.site_settings_json =
      R"({"rate_hz":10,"filter":{"mode":"fixed_height","fixed_height_m":1.0},)"
      R"("scheduling":{"per_tag":true,"max_anchors":4}})";
  {
    GatewayCosim sim(ScenarioFromText(HallScenario(seed, 10.0)), o);
    ASSERT_TRUE(sim.Start().ok());
    const double end_s = 52.0;  // the walk takes 45 s after the boards enrolled
    sim.RunUntil(end_s);

    const uint64_t walker = sim::kDeviceIdBase | 1;
    const TagScheduler::TagView* v = sim.core().scheduler().tag(walker);
    ASSERT_NE(v, nullptr) << "the gateway never scheduled the walking tag";
    EXPECT_GE(v->set_changes, 2u) << "anchor set: " << ::testing::PrintToString(v->anchors);
    EXPECT_LE(v->anchors.size(), 4u);
    EXPECT_GT(v->acked_sequence, 0u) << "the tag never applied a schedule";
    EXPECT_GE(sim.core().scheduler().counters().acks, 2u);

    ASSERT_EQ(sim.tracks().size(), 2u);
    const CosimTagTrack& walk = sim.tracks()[0];
    const CosimTagTrack& still = sim.tracks()[1];
    // The walker: 10 Hz while it walks, no gap over 500 ms across its anchor-set changes.
    const size_t moving_fixes = size_t(std::count(walk.moving.begin(), walk.moving.end(), 1));
    EXPECT_GT(moving_fixes, 400u) << "10 Hz over a 45 s walk";
    const Gap g = LongestGap(walk, end_s, /*moving_only=*/true);
    EXPECT_LE(g.longest_s, 0.5) << "walking tag: no position for " << g.longest_s << " s from " << g.at_s << " s";
    // The still tag: its still rate (1 Hz), never below it.
    const Gap gs = LongestGap(still, end_s, /*moving_only=*/false);
    EXPECT_LE(gs.longest_s, 1.5) << "still tag: no position for " << gs.longest_s << " s from " << gs.at_s << " s";
    EXPECT_GT(still.fix_t_ns.size(), 40u);
    const TagScheduler::TagView* sv = sim.core().scheduler().tag(sim::kDeviceIdBase | 2);
    ASSERT_NE(sv, nullptr);
    EXPECT_TRUE(sv->still);
    EXPECT_DOUBLE_EQ(sv->asked_hz, 1.0);
    for (const CosimTagTrack* t : {&walk, &still}) {
      std::vector<double> e;
      for (size_t i = 0; i < t->error_2d_m.size(); ++i)
        if (t->fix_t_ns[i] - t->fix_t_ns.front() > 2'000'000'000) e.push_back(t->error_2d_m[i]);
      ASSERT_FALSE(e.empty());
      std::sort(e.begin(), e.end());
      EXPECT_LT(e[size_t(0.95 * double(e.size() - 1))], 0.3) << "tag " << t->tag;
    }
  }
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Seeds, SimScheduling, ::testing::Values(1u, 7u));

}  // namespace
}  // namespace uwb::testing
