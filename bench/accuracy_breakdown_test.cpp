#include "bench/accuracy_breakdown.h"

#include <gtest/gtest.h>

#include <cmath>

namespace uwb::bench {
namespace {

constexpr int64_t kS = 1'000'000'000;

ScoredFix Fix(int64_t t_ns, double error_m) {
  ScoredFix f;
  f.estimate.t_ns = t_ns;
  f.error_2d_m = error_m;
  return f;
}

TEST(AccuracyBreakdown, SplitsByAnchorsHeardInTheLastSecondAndByTruthMotion) {
  RangeLog log;
  std::vector<RangeRow>& rows = log.tags["t"];
  // 0-10 s: anchors 0 and 1 at 10 Hz; 10-20 s: anchor 0 only; 20-30 s: nothing; 30-40 s: 0, 1, 2.
  for (int64_t t = 0; t < 40 * kS; t += kS / 10) {
    if (t < 10 * kS) {
      rows.push_back({t, 0, 5.0, NAN});
      rows.push_back({t, 1, 5.0, NAN});
    } else if (t < 20 * kS) {
      rows.push_back({t, 0, 5.0, NAN});
    } else if (t >= 30 * kS) {
      for (uint16_t a = 0; a < 3; ++a) rows.push_back({t, a, 5.0, NAN});
    }
  }
  // Truth: still until 15 s, then walking at 0.5 m/s along x.
  Tracks truth;
  for (int64_t t = 0; t <= 40 * kS; t += kS / 10) {
    TrackPoint p;
    p.t_ns = t;
    p.x = t <= 15 * kS ? 0.0 : 0.5 * double(t - 15 * kS) * 1e-9;
    truth["t"].push_back(p);
  }
  AccuracyReport report;
  std::vector<ScoredFix>& fixes = report.tags["t"].fixes;
  fixes.push_back(Fix(5 * kS, 0.1));   // 2 heard, still
  fixes.push_back(Fix(12 * kS, 0.3));  // 1 heard (anchor 1 last heard 2 s ago), still
  fixes.push_back(Fix(18 * kS, 0.4));  // 1 heard, moving
  fixes.push_back(Fix(25 * kS, 2.0));  // 0 heard, moving
  fixes.push_back(Fix(35 * kS, 0.05));  // 3 heard, moving
  fixes.push_back(Fix(35 * kS + kS / 2, 0.05));

  const ErrorBreakdown b = BreakDownErrors(report, log, truth);
  EXPECT_EQ(b.cells[2][0].fixes, 1u);
  EXPECT_EQ(b.cells[1][0].fixes, 1u);
  EXPECT_EQ(b.cells[1][1].fixes, 1u);
  EXPECT_EQ(b.cells[0][1].fixes, 1u);
  EXPECT_EQ(b.cells[3][1].fixes, 2u);
  EXPECT_EQ(b.fixes(), 6u);
  EXPECT_DOUBLE_EQ(b.cells[0][1].sum_sq_m2, 4.0);
  EXPECT_NEAR(b.sum_sq_m2(), 0.01 + 0.09 + 0.16 + 4.0 + 0.005, 1e-12);

  ErrorBreakdown twice = b;
  twice.Merge(b);
  EXPECT_EQ(twice.cells[3][1].fixes, 4u);

  const std::string text = FormatBreakdown(b, "  ");
  EXPECT_NE(text.find("heard 0  moving:      1 fixes, rmse 2.000 m,  94 % of the squared error"), std::string::npos)
      << text;
  EXPECT_NE(text.find("heard 3+ moving"), std::string::npos) << text;
  EXPECT_EQ(text.find("heard 0  still"), std::string::npos) << text;  // empty cells are not printed
}

TEST(AccuracyBreakdown, TagAbsentFromTheLogCountsAsNothingHeard) {
  RangeLog log;
  Tracks truth;
  AccuracyReport report;
  report.tags["ghost"].fixes.push_back(Fix(kS, 1.0));
  const ErrorBreakdown b = BreakDownErrors(report, log, truth);
  EXPECT_EQ(b.cells[0][0].fixes, 1u);  // no truth: not known to move
}

}  // namespace
}  // namespace uwb::bench
