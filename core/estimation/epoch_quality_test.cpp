#include "core/estimation/epoch_quality.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

MeasurementStatus Outcome(MeasurementResult r, float ratio, bool nlos = false) {
  MeasurementStatus s;
  s.result = r;
  s.test_ratio = Scalar(ratio);
  s.nlos_suspected = nlos;
  return s;
}

TEST(EpochQuality, MeanTestRatioIsOverFusedRangesOnly) {
  EpochQuality q;
  q.Add(Outcome(MeasurementResult::kFused, 0.25f));
  q.Add(Outcome(MeasurementResult::kFused, 0.75f, /*nlos=*/true));
  q.Add(Outcome(MeasurementResult::kRejectedGate, 9.0f));  // counted as rejected, not averaged
  q.Add(Outcome(MeasurementResult::kBuffered, 0.0f));
  q.Add(Outcome(MeasurementResult::kRejectedNlos, 0.0f, /*nlos=*/true));
  q.Add(Outcome(MeasurementResult::kUnknownAnchor, 0.0f));
  EXPECT_EQ(q.fused, 2u);
  EXPECT_EQ(q.rejected, 3u);
  EXPECT_EQ(q.nlos, 2u);
  EXPECT_DOUBLE_EQ(q.mean_test_ratio(), 0.5);
}

TEST(EpochQuality, NothingFusedMeansZero) {
  EpochQuality q;
  EXPECT_EQ(q.mean_test_ratio(), 0.0);
  q.Add(Outcome(MeasurementResult::kRejectedGate, 4.0f));
  EXPECT_EQ(q.mean_test_ratio(), 0.0);
  EXPECT_EQ(q.rejected, 1u);
}

}  // namespace
}  // namespace uwb
