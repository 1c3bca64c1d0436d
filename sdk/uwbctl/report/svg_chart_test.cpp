#include "sdk/uwbctl/report/svg_chart.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(SvgChartTest, NiceTicksAreRoundNumbersInRange) {
  const std::vector<double> t = NiceTicks(0, 9.3, 8);
  ASSERT_FALSE(t.empty());
  EXPECT_DOUBLE_EQ(t.front(), 0);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 2);
  EXPECT_LE(t.back(), 9.3);
  EXPECT_DOUBLE_EQ(NiceTicks(-0.13, 0.31, 6)[1] - NiceTicks(-0.13, 0.31, 6)[0], 0.1);
}

TEST(SvgChartTest, DecimationKeepsSpikes) {
  std::vector<XY> pts;
  for (int i = 0; i < 10000; ++i) pts.emplace_back(i, i == 5678 ? 9.0 : 0.1);
  const std::vector<XY> d = DecimateKeepExtremes(pts, 500);
  EXPECT_LE(d.size(), 500u);
  bool spike = false;
  for (const XY& p : d) spike |= p.second == 9.0;
  EXPECT_TRUE(spike);
  EXPECT_EQ(DecimateKeepExtremes(std::vector<XY>(pts.begin(), pts.begin() + 10), 500).size(), 10u);
}

TEST(SvgChartTest, EqualAspectWidensTheShorterAxis) {
  SvgChart c("p", 400, 300, {0, 10}, {0, 1}, true);
  EXPECT_NEAR(c.x().hi - c.x().lo, 10, 1e-9);
  EXPECT_GT(c.y().hi - c.y().lo, 1);
  const std::string svg = c.Finish();
  EXPECT_EQ(svg.rfind("<svg ", 0), 0u);
}

}  // namespace
}  // namespace uwb
