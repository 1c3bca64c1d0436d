// Two-way ranging (TWR) arithmetic over DW3000 40-bit timestamps.
//
// Roles: the INITIATOR (the tag, clock "A") sends the poll; the RESPONDER (an anchor, clock "B")
// answers. Every timestamp is a raw 40-bit device time in ticks of 1/(128 x 499.2 MHz) (see
// core/time/device_time.h), read from the clock named in the field: `..._by_tag` fields are in the
// tag's clock, `..._by_anchor` fields in the anchor's clock. Timestamps mark the RMARKER and must
// already include the antenna delays (the radio adds them when its TX_ANTD / RX antenna delay
// registers are set; otherwise apply them with ApplyTxAntennaDelay / ApplyRxAntennaDelay).
//
// Intervals (all in ticks of the clock that measured them, wrap-safe via DeviceTimeDiff):
//   Ra = response_rx_by_tag   - poll_tx_by_tag        round trip seen by the tag
//   Db = response_tx_by_anchor - poll_rx_by_anchor    reply time of the anchor
//   Rb = final_rx_by_anchor   - response_tx_by_anchor round trip seen by the anchor   (DS only)
//   Da = final_tx_by_tag      - response_rx_by_tag    reply time of the tag           (DS only)
//
// Arithmetic is int64 for the intervals and double for everything after (never Scalar: a float has
// 24 bits, a 10 ms reply is 6.4e8 ticks). The functions are pure, allocation-free, thread-safe and
// build on the microcontroller (double is software-emulated on an ESP32; a few operations per range).
//
// Clock model used in the documentation and tests: a clock with offset e counts (1 + e) x kDeviceTicks
// per true second. For a true time of flight tau (ticks of an ideal clock):
//   SS-TWR uncorrected error  = tau*eA + Db_true*(eA - eB)/2
//   SS-TWR corrected (exact c) = tau*eA
//   symmetric DS-TWR error    = tau*(eA + eB)/2 + (eA - eB)*(Db_true - Da_true)/4
//   asymmetric DS-TWR result  = tau*(1 + eA)*(1 + eB)/(1 + (eA + eB)/2)  (error ~ tau*(eA + eB)/2)
#pragma once

#include <cstdint>

#include "core/common/status.h"
#include "core/time/device_time.h"

namespace uwb {

// Timestamps of a single-sided exchange (poll, response).
struct SsTwrTimestamps {
  uint64_t poll_tx_by_tag = 0;
  uint64_t poll_rx_by_anchor = 0;
  uint64_t response_tx_by_anchor = 0;
  uint64_t response_rx_by_tag = 0;
};

// Timestamps of a double-sided exchange (poll, response, final).
struct DsTwrTimestamps {
  uint64_t poll_tx_by_tag = 0;
  uint64_t poll_rx_by_anchor = 0;
  uint64_t response_tx_by_anchor = 0;
  uint64_t response_rx_by_tag = 0;
  uint64_t final_tx_by_tag = 0;
  uint64_t final_rx_by_anchor = 0;
};

// The four TWR intervals, ticks of the clock that measured each (see the top of this file). Doubles so
// that simulators and tests can feed exact sub-tick values; from timestamps they are whole ticks.
struct TwrIntervals {
  double round_a_ticks = 0;  // Ra, tag clock
  double reply_b_ticks = 0;  // Db, anchor clock
  double round_b_ticks = 0;  // Rb, anchor clock (DS only)
  double reply_a_ticks = 0;  // Da, tag clock (DS only)
};

struct TofResult {
  double tof_ticks = 0;  // one-way time of flight, ticks (of the tag's clock for SS-TWR)
  double range_m = 0;    // tof_ticks x kMetresPerDeviceTick (vacuum speed of light)
};

// Plausibility limits. An interval outside (0, max_interval_s] gives kInvalidArgument (a reply
// longer than the round trip shows up as a ToF below min_range_m). A ToF outside
// [min_range_m, max_range_m] gives kOutOfRange. Negative ranges down to min_range_m are kept on
// purpose: at short distance antenna-delay error and noise legitimately push a range below zero.
struct TwrLimits {
  double max_interval_s = 0.5;  // far below the 8.6 s half-wrap of DeviceTimeDiff
  double min_range_m = -5.0;
  double max_range_m = 1000.0;
};

// Ratio of the 13-bit signed COE_PPM field (CIA_DIAG_0) read by the initiator on the response frame:
// c = coe_ppm / 2^26 (0.0149 ppm per LSB). Sign convention (as in Qorvo's SS-TWR initiator example,
// which uses ToF = (Ra - Db*(1 - c))/2): c > 0 when the RESPONDER's clock runs FASTER than the
// initiator's. Check this sign against your radio's user manual before trusting it in a driver; the
// SS-TWR tests pin the convention of SsTwrTofCorrected.
constexpr double ClockOffsetRatioFromCoePpm(int16_t coe_ppm) {
  return static_cast<double>(coe_ppm) / static_cast<double>(uint32_t{1} << 26);
}

// Clock offset c for responder offset eB and initiator offset eA (both relative to true time) that
// makes SsTwrTofCorrected exact: c = 1 - (1 + eA)/(1 + eB) = (eB - eA)/(1 + eB). It differs from
// (eB - eA) by (eB - eA)*eB, under 1.6e-9 at +/-40 ppm, i.e. below one COE_PPM LSB (1.49e-8).
constexpr double ExactClockOffsetRatio(double responder_offset, double initiator_offset) {
  return (responder_offset - initiator_offset) / (1.0 + responder_offset);
}

// Interval extraction from timestamps: wrap-safe differences; negative or absurd intervals give
// kInvalidArgument.
Result<TwrIntervals> SsTwrIntervals(const SsTwrTimestamps& ts, const TwrLimits& limits = {});
Result<TwrIntervals> DsTwrIntervals(const DsTwrTimestamps& ts, const TwrLimits& limits = {});

// SS-TWR without clock correction: ToF = (Ra - Db)/2.
Result<TofResult> SsTwrTof(const TwrIntervals& iv, const TwrLimits& limits = {});
Result<TofResult> SsTwrTof(const SsTwrTimestamps& ts, const TwrLimits& limits = {});

// SS-TWR with clock-offset correction: ToF = (Ra - Db*(1 - c))/2, c as documented above
// (|c| must be below 1e-3, i.e. 1000 ppm, else kInvalidArgument). Residual error with a measured c of
// error dc: tau*eA + Db*dc/2 (0.03 ppm noise and a 450 us reply: 6.8 ps = 2 mm).
Result<TofResult> SsTwrTofCorrected(const TwrIntervals& iv, double clock_offset_ratio,
                                    const TwrLimits& limits = {});
Result<TofResult> SsTwrTofCorrected(const SsTwrTimestamps& ts, double clock_offset_ratio,
                                    const TwrLimits& limits = {});

// Symmetric DS-TWR: ToF = ((Ra - Db) + (Rb - Da))/4. Accurate only when Da ~ Db.
Result<TofResult> DsTwrTofSymmetric(const TwrIntervals& iv, const TwrLimits& limits = {});
Result<TofResult> DsTwrTofSymmetric(const DsTwrTimestamps& ts, const TwrLimits& limits = {});

// Asymmetric DS-TWR: ToF = (Ra*Rb - Da*Db)/(Ra + Rb + Da + Db), any reply times.
// Overflow: Ra*Rb reaches 4e17 ticks^2 at 10 ms and overflows int64 past ~47 ms, so the numerator is
// evaluated in double as Ra*(Rb - Da) + Da*(Ra - Db), which is algebraically identical and avoids the
// cancellation of two ~1e17 products (no __int128: the ESP32 toolchain lacks it).
Result<TofResult> DsTwrTofAsymmetric(const TwrIntervals& iv, const TwrLimits& limits = {});
Result<TofResult> DsTwrTofAsymmetric(const DsTwrTimestamps& ts, const TwrLimits& limits = {});

// Antenna delays (ticks). The radio timestamps the digital RMARKER; the antenna sees a TX that much
// later and an RX that much earlier. When the radio's delay registers are zero, correct raw
// timestamps with these before the TWR functions (wrapped to 40 bits).
constexpr uint64_t ApplyTxAntennaDelay(uint64_t raw_tx_ticks, uint32_t tx_antenna_delay_ticks) {
  return DeviceTimeAdd(raw_tx_ticks, static_cast<int64_t>(tx_antenna_delay_ticks));
}
constexpr uint64_t ApplyRxAntennaDelay(uint64_t raw_rx_ticks, uint32_t rx_antenna_delay_ticks) {
  return DeviceTimeAdd(raw_rx_ticks, -static_cast<int64_t>(rx_antenna_delay_ticks));
}

struct AntennaDelays {
  uint32_t tx_ticks = 0;
  uint32_t rx_ticks = 0;
};

// Apply each device's delays to every timestamp of an exchange.
SsTwrTimestamps ApplyAntennaDelays(const SsTwrTimestamps& raw, const AntennaDelays& tag,
                                   const AntennaDelays& anchor);
DsTwrTimestamps ApplyAntennaDelays(const DsTwrTimestamps& raw, const AntennaDelays& tag,
                                   const AntennaDelays& anchor);

// The TX timestamp a responder must report for a delayed transmission requested at
// `requested_dx_ticks`: the radio drops the low 9 bits (DelayedTxTime) and the timestamp includes the
// TX antenna delay. Reporting the requested time instead costs up to 511 ticks (8 ns) of Db, i.e.
// up to 1.2 m of SS-TWR range.
constexpr uint64_t DelayedTxTimestamp(uint64_t requested_dx_ticks, uint32_t tx_antenna_delay_ticks) {
  return ApplyTxAntennaDelay(DelayedTxTime(requested_dx_ticks), tx_antenna_delay_ticks);
}

// Range from a time of flight in ticks, metres (vacuum speed of light).
constexpr double RangeMFromTofTicks(double tof_ticks) { return DeviceTicksToMetres(tof_ticks); }

}  // namespace uwb
