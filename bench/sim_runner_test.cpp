#include "bench/sim_runner.h"

#include <gtest/gtest.h>

namespace uwb::bench {
namespace {

TEST(ScenarioWithSeedTest, ReplacesTheSeedOfTheSimTableOnly) {
  const std::string in =
      "[[tags]]\nid = 1\nseed = 7\npoints = [\n  [2.0, 2.0],\n  [3.0, 2.0],\n]\n"
      "[sim]   # simulator\nseed = 35\nclock_ppm_spread = 10.0\n[ranging]\nrate_hz = 10.0\n";
  const std::string out = ScenarioWithSeed(in, 4);
  EXPECT_EQ(out,
            "[[tags]]\nid = 1\nseed = 7\npoints = [\n  [2.0, 2.0],\n  [3.0, 2.0],\n]\n"
            "[sim]   # simulator\nseed = 4\nclock_ppm_spread = 10.0\n[ranging]\nrate_hz = 10.0\n");
}

TEST(ScenarioWithSeedTest, AddsTheSeedOrTheTable) {
  EXPECT_EQ(ScenarioWithSeed("[sim]\nclock_ppm_spread = 1.0\n[phy]\nchannel = 5\n", 2),
            "[sim]\nclock_ppm_spread = 1.0\nseed = 2\n[phy]\nchannel = 5\n");
  EXPECT_EQ(ScenarioWithSeed("[sim]\nseeds_extra = 3\n", 9), "[sim]\nseeds_extra = 3\nseed = 9\n");
  EXPECT_EQ(ScenarioWithSeed("[phy]\nchannel = 5\n", 3), "[phy]\nchannel = 5\n\n[sim]\nseed = 3\n");
}

}  // namespace
}  // namespace uwb::bench
