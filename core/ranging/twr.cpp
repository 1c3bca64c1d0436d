#include "core/ranging/twr.h"

#include <cmath>

namespace uwb {
namespace {

bool IntervalOk(double ticks, const TwrLimits& limits) {
  const double max_ticks = SecondsToDeviceTicks(limits.max_interval_s);
  return std::isfinite(ticks) && ticks > 0.0 && ticks <= max_ticks;
}

Status CheckSs(const TwrIntervals& iv, const TwrLimits& limits) {
  if (!IntervalOk(iv.round_a_ticks, limits)) {
    return Status(StatusCode::kInvalidArgument, "twr: round trip Ra not in (0, max_interval_s]");
  }
  if (!IntervalOk(iv.reply_b_ticks, limits)) {
    return Status(StatusCode::kInvalidArgument, "twr: reply time Db not in (0, max_interval_s]");
  }
  return Status::Ok();
}

Status CheckDs(const TwrIntervals& iv, const TwrLimits& limits) {
  const Status ss = CheckSs(iv, limits);
  if (!ss.ok()) return ss;
  if (!IntervalOk(iv.round_b_ticks, limits)) {
    return Status(StatusCode::kInvalidArgument, "twr: round trip Rb not in (0, max_interval_s]");
  }
  if (!IntervalOk(iv.reply_a_ticks, limits)) {
    return Status(StatusCode::kInvalidArgument, "twr: reply time Da not in (0, max_interval_s]");
  }
  return Status::Ok();
}

Result<TofResult> MakeResult(double tof_ticks, const TwrLimits& limits) {
  const double range_m = RangeMFromTofTicks(tof_ticks);
  if (!std::isfinite(range_m) || range_m < limits.min_range_m || range_m > limits.max_range_m) {
    return Status(StatusCode::kOutOfRange, "twr: time of flight outside [min_range_m, max_range_m]");
  }
  return TofResult{tof_ticks, range_m};
}

}  // namespace

Result<TwrIntervals> SsTwrIntervals(const SsTwrTimestamps& ts, const TwrLimits& limits) {
  TwrIntervals iv;
  iv.round_a_ticks = static_cast<double>(DeviceTimeDiff(ts.response_rx_by_tag, ts.poll_tx_by_tag));
  iv.reply_b_ticks =
      static_cast<double>(DeviceTimeDiff(ts.response_tx_by_anchor, ts.poll_rx_by_anchor));
  const Status s = CheckSs(iv, limits);
  if (!s.ok()) return s;
  return iv;
}

Result<TwrIntervals> DsTwrIntervals(const DsTwrTimestamps& ts, const TwrLimits& limits) {
  TwrIntervals iv;
  iv.round_a_ticks = static_cast<double>(DeviceTimeDiff(ts.response_rx_by_tag, ts.poll_tx_by_tag));
  iv.reply_b_ticks =
      static_cast<double>(DeviceTimeDiff(ts.response_tx_by_anchor, ts.poll_rx_by_anchor));
  iv.round_b_ticks =
      static_cast<double>(DeviceTimeDiff(ts.final_rx_by_anchor, ts.response_tx_by_anchor));
  iv.reply_a_ticks = static_cast<double>(DeviceTimeDiff(ts.final_tx_by_tag, ts.response_rx_by_tag));
  const Status s = CheckDs(iv, limits);
  if (!s.ok()) return s;
  return iv;
}

Result<TofResult> SsTwrTof(const TwrIntervals& iv, const TwrLimits& limits) {
  const Status s = CheckSs(iv, limits);
  if (!s.ok()) return s;
  return MakeResult((iv.round_a_ticks - iv.reply_b_ticks) / 2.0, limits);
}

Result<TofResult> SsTwrTof(const SsTwrTimestamps& ts, const TwrLimits& limits) {
  const Result<TwrIntervals> iv = SsTwrIntervals(ts, limits);
  if (!iv.ok()) return iv.status();
  return SsTwrTof(*iv, limits);
}

Result<TofResult> SsTwrTofCorrected(const TwrIntervals& iv, double clock_offset_ratio,
                                    const TwrLimits& limits) {
  const Status s = CheckSs(iv, limits);
  if (!s.ok()) return s;
  if (!std::isfinite(clock_offset_ratio) || std::fabs(clock_offset_ratio) >= 1e-3) {
    return Status(StatusCode::kInvalidArgument, "twr: clock offset ratio not in (-1e-3, 1e-3)");
  }
  // Db*(1 - c) is the reply time expressed in ticks of the tag's clock.
  const double reply_in_tag_ticks = iv.reply_b_ticks - iv.reply_b_ticks * clock_offset_ratio;
  return MakeResult((iv.round_a_ticks - reply_in_tag_ticks) / 2.0, limits);
}

Result<TofResult> SsTwrTofCorrected(const SsTwrTimestamps& ts, double clock_offset_ratio,
                                    const TwrLimits& limits) {
  const Result<TwrIntervals> iv = SsTwrIntervals(ts, limits);
  if (!iv.ok()) return iv.status();
  return SsTwrTofCorrected(*iv, clock_offset_ratio, limits);
}

Result<TofResult> DsTwrTofSymmetric(const TwrIntervals& iv, const TwrLimits& limits) {
  const Status s = CheckDs(iv, limits);
  if (!s.ok()) return s;
  const double tof = ((iv.round_a_ticks - iv.reply_b_ticks) + (iv.round_b_ticks - iv.reply_a_ticks)) / 4.0;
  return MakeResult(tof, limits);
}

Result<TofResult> DsTwrTofSymmetric(const DsTwrTimestamps& ts, const TwrLimits& limits) {
  const Result<TwrIntervals> iv = DsTwrIntervals(ts, limits);
  if (!iv.ok()) return iv.status();
  return DsTwrTofSymmetric(*iv, limits);
}

Result<TofResult> DsTwrTofAsymmetric(const TwrIntervals& iv, const TwrLimits& limits) {
  const Status s = CheckDs(iv, limits);
  if (!s.ok()) return s;
  const double ra = iv.round_a_ticks;
  const double db = iv.reply_b_ticks;
  const double rb = iv.round_b_ticks;
  const double da = iv.reply_a_ticks;
  // Ra*Rb - Da*Db == Ra*(Rb - Da) + Da*(Ra - Db): the differences are small and exact for whole ticks.
  const double numerator = ra * (rb - da) + da * (ra - db);
  const double denominator = ra + rb + da + db;  // > 0: every interval was checked positive
  return MakeResult(numerator / denominator, limits);
}

Result<TofResult> DsTwrTofAsymmetric(const DsTwrTimestamps& ts, const TwrLimits& limits) {
  const Result<TwrIntervals> iv = DsTwrIntervals(ts, limits);
  if (!iv.ok()) return iv.status();
  return DsTwrTofAsymmetric(*iv, limits);
}

SsTwrTimestamps ApplyAntennaDelays(const SsTwrTimestamps& raw, const AntennaDelays& tag,
                                   const AntennaDelays& anchor) {
  SsTwrTimestamps out;
  out.poll_tx_by_tag = ApplyTxAntennaDelay(raw.poll_tx_by_tag, tag.tx_ticks);
  out.poll_rx_by_anchor = ApplyRxAntennaDelay(raw.poll_rx_by_anchor, anchor.rx_ticks);
  out.response_tx_by_anchor = ApplyTxAntennaDelay(raw.response_tx_by_anchor, anchor.tx_ticks);
  out.response_rx_by_tag = ApplyRxAntennaDelay(raw.response_rx_by_tag, tag.rx_ticks);
  return out;
}

DsTwrTimestamps ApplyAntennaDelays(const DsTwrTimestamps& raw, const AntennaDelays& tag,
                                   const AntennaDelays& anchor) {
  DsTwrTimestamps out;
  out.poll_tx_by_tag = ApplyTxAntennaDelay(raw.poll_tx_by_tag, tag.tx_ticks);
  out.poll_rx_by_anchor = ApplyRxAntennaDelay(raw.poll_rx_by_anchor, anchor.rx_ticks);
  out.response_tx_by_anchor = ApplyTxAntennaDelay(raw.response_tx_by_anchor, anchor.tx_ticks);
  out.response_rx_by_tag = ApplyRxAntennaDelay(raw.response_rx_by_tag, tag.rx_ticks);
  out.final_tx_by_tag = ApplyTxAntennaDelay(raw.final_tx_by_tag, tag.tx_ticks);
  out.final_rx_by_anchor = ApplyRxAntennaDelay(raw.final_rx_by_anchor, anchor.rx_ticks);
  return out;
}

}  // namespace uwb
