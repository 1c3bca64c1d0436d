#include "core/time/device_time.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(DeviceTimeTest, TickIsAbout15ps) {
  EXPECT_NEAR(kDeviceTickSeconds * 1e12, 15.65, 0.01);
  EXPECT_NEAR(kMetresPerDeviceTick * 1e3, 4.69, 0.01);
  EXPECT_NEAR(DeviceTicksToSeconds(static_cast<double>(kDeviceTimeWrap)), 17.207, 0.001);
}

TEST(DeviceTimeTest, DiffAcrossWrap) {
  const uint64_t before = kDeviceTimeWrap - 100;
  const uint64_t after = 50;
  EXPECT_EQ(DeviceTimeDiff(after, before), 150);
  EXPECT_EQ(DeviceTimeDiff(before, after), -150);
  EXPECT_EQ(DeviceTimeAdd(before, 150), after);
  EXPECT_EQ(DeviceTimeAdd(after, -150), before);
}

TEST(DeviceTimeTest, DiffWithoutWrap) {
  EXPECT_EQ(DeviceTimeDiff(1000, 400), 600);
  EXPECT_EQ(DeviceTimeDiff(400, 1000), -600);
  // Half a wrap minus one tick is still forward.
  EXPECT_EQ(DeviceTimeDiff((kDeviceTimeWrap >> 1) - 1, 0), static_cast<int64_t>((kDeviceTimeWrap >> 1) - 1));
}

TEST(DeviceTimeTest, DelayedTxDropsLow9Bits) {
  EXPECT_EQ(DelayedTxTime(0x12345678FF), 0x1234567800u);
  EXPECT_EQ(DelayedTxTime(1023), 512u);
  EXPECT_EQ(DelayedTxTime(kDeviceTimeWrap + 600), 512u);
}

}  // namespace
}  // namespace uwb
