#include "firmware/sim/device_clock.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/time/device_time.h"

namespace uwb::sim {
namespace {

constexpr int64_t kSecondPs = 1'000'000'000'000;

// Offset measured the way a TWR peer would see it: counted ticks over a known true interval.
double MeasuredPpm(DeviceClock& c, int64_t t0, int64_t t1) {
  const long double ticks = c.TicksAt(t1) - c.TicksAt(t0);
  const long double nominal = kDeviceTicksPerSecond * static_cast<long double>(t1 - t0) * 1e-12L;
  return static_cast<double>((ticks / nominal - 1.0L) * 1e6L);
}

TEST(DeviceClock, MeasuredOffsetEqualsConfiguredPpm) {
  for (double ppm : {-20.0, -7.5, 0.0, 3.25, 20.0}) {
    ClockParams p;
    p.initial_ppm = ppm;
    p.start_ticks = 123456789;
    DeviceClock c(p);
    EXPECT_NEAR(MeasuredPpm(c, 0, 2 * kSecondPs), ppm, 1e-6) << ppm;
    // Over 100 ms counted in whole 40-bit register values: within one tick of the model.
    const int64_t dt = kSecondPs / 10;
    const int64_t reg = DeviceTimeDiff(c.TimestampAt(5 * kSecondPs + dt), c.TimestampAt(5 * kSecondPs));
    EXPECT_NEAR(static_cast<double>(reg), kDeviceTicksPerSecond * 0.1 * (1 + ppm * 1e-6), 1.0);
  }
}

TEST(DeviceClock, RegisterWrapsAt40Bits) {
  ClockParams p;
  p.start_ticks = kDeviceTimeWrap - 1000;  // wraps 1000 ticks (~15.6 ns) after t = 0
  DeviceClock c(p);
  EXPECT_EQ(c.TimestampAt(0), kDeviceTimeWrap - 1000);
  const uint64_t after = c.TimestampAt(100'000);  // 100 ns later: ~6390 ticks
  EXPECT_LT(after, 6000u);
  EXPECT_EQ(DeviceTimeDiff(after, c.TimestampAt(0)), static_cast<int64_t>(std::floor(6389.76)));
  // One wrap period (2^40 ticks, 17.2 s) later the register shows the same value again.
  const int64_t wrap_ps = std::llround(static_cast<double>(kDeviceTimeWrap) / kDeviceTicksPerSecond * 1e12);
  EXPECT_LE(std::abs(DeviceTimeDiff(c.TimestampAt(wrap_ps), c.TimestampAt(0))), 1);
}

TEST(DeviceClock, InverseIsConsistent) {
  ClockParams p;
  p.initial_ppm = 12;
  p.drift_ppm_per_sqrt_s = 0.5;
  p.start_ticks = 987654321987ull;
  p.seed = 3;
  DeviceClock c(p);
  for (int64_t t : {int64_t{0}, int64_t{1234567}, 3 * kSecondPs + 17, 40 * kSecondPs + 999}) {
    const long double ticks = c.TicksAt(t);
    const int64_t back = c.TimeAtTicks(ticks);
    EXPECT_LE(std::llabs(back - t), 1) << t;
  }
}

TEST(DeviceClock, DriftIsARandomWalkInsideTheBound) {
  ClockParams p;
  p.initial_ppm = 18;
  p.drift_ppm_per_sqrt_s = 0.2;
  p.max_abs_ppm = 20;
  p.seed = 11;
  DeviceClock c(p);
  double lo = 100, hi = -100;
  bool changed = false;
  for (int s = 0; s < 2000; ++s) {
    const double ppm = c.PpmAt(s * kSecondPs);
    lo = std::min(lo, ppm);
    hi = std::max(hi, ppm);
    changed |= ppm != 18.0;
  }
  EXPECT_TRUE(changed);
  EXPECT_LE(hi, 20.0);
  EXPECT_GE(lo, -20.0);
  // Slow: one step moves about 0.2 ppm, not more than 1 ppm.
  EXPECT_LT(std::abs(c.PpmAt(1001 * kSecondPs) - c.PpmAt(1000 * kSecondPs)), 1.0);
  // Same seed -> same walk; other seed -> different.
  DeviceClock same(p);
  EXPECT_EQ(same.PpmAt(1500 * kSecondPs), c.PpmAt(1500 * kSecondPs));
  p.seed = 12;
  DeviceClock other(p);
  EXPECT_NE(other.PpmAt(1500 * kSecondPs), c.PpmAt(1500 * kSecondPs));
}

}  // namespace
}  // namespace uwb::sim
