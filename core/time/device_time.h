// DW3000 device time: 40-bit timestamps in ticks of 1 / (128 x 499.2 MHz) ~= 15.65 ps.
//
// A radio timestamp is the low 40 bits of a free-running counter; it wraps every 2^40 ticks
// (~17.2 s). Differences between two timestamps of the same clock are taken modulo 2^40 and are
// valid while the true interval is shorter than half the wrap period (~8.6 s), which covers every
// TWR exchange. All functions are constexpr, allocation-free and thread-safe.
#pragma once

#include <cstdint>

namespace uwb {

// Ticks per second of the DW3000 time base: 128 * 499.2 MHz = 63.8976 GHz.
inline constexpr double kDeviceTicksPerSecond = 128.0 * 499.2e6;
// One tick in seconds (~15.65 ps).
inline constexpr double kDeviceTickSeconds = 1.0 / kDeviceTicksPerSecond;
// Distance light travels in one tick, metres (~4.69 mm).
inline constexpr double kMetresPerDeviceTick = 299792458.0 / kDeviceTicksPerSecond;

inline constexpr int kDeviceTimeBits = 40;
inline constexpr uint64_t kDeviceTimeMask = (uint64_t{1} << kDeviceTimeBits) - 1;
inline constexpr uint64_t kDeviceTimeWrap = uint64_t{1} << kDeviceTimeBits;

// Delayed TX ignores the low 9 bits of the requested time: real TX times are multiples of 512 ticks.
inline constexpr uint64_t kDelayedTxGranularityTicks = 512;

// Reduce any tick count to a 40-bit timestamp.
constexpr uint64_t WrapDeviceTime(uint64_t ticks) { return ticks & kDeviceTimeMask; }

// later - earlier in ticks, modulo 2^40, as a signed value in [-2^39, 2^39).
constexpr int64_t DeviceTimeDiff(uint64_t later, uint64_t earlier) {
  const uint64_t d = (later - earlier) & kDeviceTimeMask;
  return d >= (kDeviceTimeWrap >> 1) ? static_cast<int64_t>(d) - static_cast<int64_t>(kDeviceTimeWrap)
                                     : static_cast<int64_t>(d);
}

// timestamp + delta ticks, wrapped to 40 bits (delta may be negative).
constexpr uint64_t DeviceTimeAdd(uint64_t timestamp, int64_t delta) {
  return WrapDeviceTime(timestamp + static_cast<uint64_t>(delta));
}

// The time a delayed transmission really starts when `requested` is written to DX_TIME: the low
// 9 bits are dropped. Add the TX antenna delay to get the timestamp the radio reports.
constexpr uint64_t DelayedTxTime(uint64_t requested) {
  return WrapDeviceTime(requested) & ~(kDelayedTxGranularityTicks - 1);
}

constexpr double DeviceTicksToSeconds(double ticks) { return ticks * kDeviceTickSeconds; }
constexpr double SecondsToDeviceTicks(double seconds) { return seconds * kDeviceTicksPerSecond; }
constexpr double DeviceTicksToMetres(double ticks) { return ticks * kMetresPerDeviceTick; }
constexpr double MetresToDeviceTicks(double metres) { return metres / kMetresPerDeviceTick; }

}  // namespace uwb
