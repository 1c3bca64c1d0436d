#include "daemon/core/tag_rates.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace uwb {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kTick = 200 * kMs;  // GatewayCore's slow tick

// Drives `rates` from *t_ns for `ms` milliseconds: one estimate of `tag` every `period_ms`
// (period_ms 0 = none), a Tick every 200 ms, both on the same millisecond clock.
void Drive(TagRates* rates, uint64_t tag, int64_t* t_ns, int ms, int period_ms) {
  for (int i = 0; i < ms; ++i) {
    *t_ns += kMs;
    const int64_t ms_now = *t_ns / kMs;
    if (period_ms > 0 && ms_now % period_ms == 0) rates->CountEstimate(tag);
    if (*t_ns % kTick == 0) rates->Tick(*t_ns);
  }
}

TEST(TagRates, SteadyTenHzReadsTenHz) {
  TagRates r;
  int64_t t = 0;
  r.Tick(t);
  Drive(&r, 7, &t, 8000, 100);
  EXPECT_DOUBLE_EQ(r.achieved_hz(7), 10.0);
  EXPECT_EQ(r.asked_hz(7), 0.0) << "none asked";
  EXPECT_EQ(r.achieved_hz(8), 0.0) << "unknown tag";
}

// A new tag reads its real rate after its first tick, not a ramp over the 5 s window.
TEST(TagRates, ANewTagReadsItsRateAtOnce) {
  TagRates r;
  int64_t t = 0;
  r.Tick(t);
  Drive(&r, 1, &t, 3000, 0);  // some ticks with no tag
  Drive(&r, 1, &t, 1000, 50);  // 20 Hz for 1 s
  EXPECT_DOUBLE_EQ(r.achieved_hz(1), 20.0);
}

// 10 Hz, then 2 Hz: the old rate leaves the window within 5 s (+ one tick).
TEST(TagRates, ARateChangeIsSeenWithinTheWindow) {
  TagRates r;
  int64_t t = 0;
  r.Tick(t);
  Drive(&r, 1, &t, 6000, 100);
  ASSERT_DOUBLE_EQ(r.achieved_hz(1), 10.0);
  Drive(&r, 1, &t, 2000, 500);
  // 2 s at 2 Hz + ~3 s at 10 Hz in the window: between the two.
  EXPECT_GT(r.achieved_hz(1), 2.5);
  EXPECT_LT(r.achieved_hz(1), 10.0);
  Drive(&r, 1, &t, 3200, 500);
  EXPECT_NEAR(r.achieved_hz(1), 2.0, 0.1);
}

// The window is 5 s wide (to one tick), not the whole history.
TEST(TagRates, TheWindowIsFiveSeconds) {
  TagRates r;
  int64_t t = 0;
  r.Tick(t);
  Drive(&r, 1, &t, 10000, 100);  // 100 estimates
  const double hz = r.achieved_hz(1);
  EXPECT_DOUBLE_EQ(hz, 10.0);
  // Estimates of the last 4.8..5 s only: count them by stopping and watching the rate fall.
  Drive(&r, 1, &t, 2000, 0);
  // 3 s of the window still hold estimates (30 of them) over a 4.8..5 s span.
  EXPECT_NEAR(r.achieved_hz(1), 30.0 / 5.0, 0.3);
}

TEST(TagRates, AStoppedTagFallsToZeroAndIsDropped) {
  TagRates r;
  int64_t t = 0;
  r.Tick(t);
  Drive(&r, 3, &t, 2000, 100);
  EXPECT_GT(r.achieved_hz(3), 0.0);
  EXPECT_EQ(r.size(), 1u);
  Drive(&r, 3, &t, 5400, 0);
  EXPECT_EQ(r.achieved_hz(3), 0.0);
  EXPECT_EQ(r.size(), 0u) << "no asked rate, nothing in the window: no state kept";
}

TEST(TagRates, AskedRateIsKeptValidatedAndForgotten) {
  TagRates r;
  EXPECT_TRUE(r.SetAsked(5, 10.0));
  EXPECT_EQ(r.asked_hz(5), 10.0);
  EXPECT_FALSE(r.SetAsked(5, -1.0));
  EXPECT_FALSE(r.SetAsked(5, std::numeric_limits<double>::quiet_NaN()));
  EXPECT_FALSE(r.SetAsked(5, std::numeric_limits<double>::infinity()));
  EXPECT_EQ(r.asked_hz(5), 10.0) << "a refused value keeps the old one";
  int64_t t = 0;
  r.Tick(t);
  Drive(&r, 5, &t, 6000, 0);
  EXPECT_EQ(r.asked_hz(5), 10.0) << "an asked rate survives a tag with no estimates";
  EXPECT_EQ(r.achieved_hz(5), 0.0);
  EXPECT_TRUE(r.SetAsked(5, 1.0));
  EXPECT_EQ(r.asked_hz(5), 1.0);
  r.Forget(5);
  EXPECT_EQ(r.asked_hz(5), 0.0);
  EXPECT_EQ(r.size(), 0u);
}

TEST(TagRates, EstimatesBeforeTheFirstTickHaveNoTimeBaseAndAreDropped) {
  TagRates r;
  for (int i = 0; i < 50; ++i) r.CountEstimate(2);
  r.Tick(1'000 * kMs);
  EXPECT_EQ(r.achieved_hz(2), 0.0);
  r.CountEstimate(2);
  r.CountEstimate(2);
  r.Tick(1'200 * kMs);
  EXPECT_DOUBLE_EQ(r.achieved_hz(2), 10.0);
}

// Ticks far apart (a stalled core) still count every estimate, over the real span.
TEST(TagRates, ALongTickGapKeepsItsBucket) {
  TagRates r;
  r.Tick(0);
  for (int i = 0; i < 35; ++i) r.CountEstimate(4);
  r.Tick(7'000 * kMs);
  EXPECT_DOUBLE_EQ(r.achieved_hz(4), 5.0);
  // A tick that does not move forward is ignored (no division by zero, nothing lost).
  r.CountEstimate(4);
  r.Tick(7'000 * kMs);
  r.Tick(6'000 * kMs);
  EXPECT_DOUBLE_EQ(r.achieved_hz(4), 5.0);
  r.Tick(7'200 * kMs);
  EXPECT_GT(r.achieved_hz(4), 0.0);
  EXPECT_TRUE(std::isfinite(r.achieved_hz(4)));
}

TEST(TagRates, TagsAreMeasuredSeparately) {
  TagRates r;
  int64_t t = 0;
  r.Tick(t);
  for (int i = 0; i < 6000; ++i) {
    t += kMs;
    if ((t / kMs) % 100 == 0) r.CountEstimate(1);
    if ((t / kMs) % 1000 == 0) r.CountEstimate(2);
    if (t % kTick == 0) r.Tick(t);
  }
  EXPECT_DOUBLE_EQ(r.achieved_hz(1), 10.0);
  EXPECT_DOUBLE_EQ(r.achieved_hz(2), 1.0);
}

}  // namespace
}  // namespace uwb
