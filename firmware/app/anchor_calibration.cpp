#include "firmware/app/anchor_calibration.h"

#include <cmath>

#include "firmware/app/tdma.h"

namespace uwb {

void AnchorCalibration::Configure(const BoardConfig& config, uint16_t address, uint16_t pan,
                                  uint16_t tx_antenna_delay_ticks) {
  const bool same_run = config.calibration.active() && config.calibration.run_id == plan_.run_id;
  plan_ = config.calibration;
  superframe_us_ = config.schedule.superframe_period_us;
  slot_ = CalibrationSlotOf(config, address);
  if (!same_run) counters_ = CalibrationCounters{};
  peer_count_ = 0;
  for (size_t j = 0; j < config.anchor_count; ++j) {
    if (config.anchors[j].id != address) peers_[peer_count_++] = config.anchors[j].id;
  }
  per_slot_ = static_cast<uint8_t>(MaxAnchorsForSlot(RangingMethod::kDsTwr, TwrTiming{}, plan_.slot_length_us));
  const uint32_t passes = peer_count_ == 0 ? 0u : (uint32_t{peer_count_} + per_slot_ - 1) / per_slot_;
  total_slots_ = slot_ < 0 ? 0u : plan_.rounds * passes;
  TagRanging::Settings s;
  s.address = address;
  s.pan = pan;
  s.tx_antenna_delay_ticks = tx_antenna_delay_ticks;
  s.method = RangingMethod::kDsTwr;
  // Ignored: Configure fails only while busy (REQUIRES) or with too many anchors (none here).
  ranging_.Configure(s).IgnoreError();
}

int64_t AnchorCalibration::NextSlotNs(int64_t now_ns) const {
  if (slot_ < 0 || counters_.slots >= total_slots_ || superframe_us_ == 0) return INT64_MAX;
  const int64_t period = int64_t{superframe_us_} * 1000;
  const int64_t offset = (int64_t{plan_.first_slot_start_us} + int64_t{slot_} * plan_.slot_length_us) * 1000;
  int64_t k = 0;
  if (now_ns > offset) k = (now_ns - offset + period - 1) / period;
  return k * period + offset;
}

uint32_t AnchorCalibration::StartSlot(int64_t now_ns) {
  (void)now_ns;
  if (busy() || slot_ < 0 || counters_.slots >= total_slots_) return kNoTimeout;
  const uint32_t passes = (uint32_t{peer_count_} + per_slot_ - 1) / per_slot_;
  const uint32_t first = (counters_.slots % passes) * per_slot_;
  const uint32_t n = peer_count_ - first < per_slot_ ? peer_count_ - first : per_slot_;
  ++counters_.slots;
  if (!ranging_.SetAnchors(std::span<const uint16_t>(peers_.data() + first, n)).ok()) return kNoTimeout;
  return ranging_.StartRound();
}

uint32_t AnchorCalibration::OnEvent(hal::RadioEvent event, int64_t now_ns) {
  if (!busy()) return kNoTimeout;
  const uint32_t t = ranging_.OnEvent(event);
  if (!busy()) Report(now_ns);
  return t;
}

void AnchorCalibration::Report(int64_t now_ns) {
  (void)now_ns;
  const RoundResult& r = ranging_.result();
  for (size_t i = 0; i < r.count; ++i) {
    if (r.samples[i].status == SampleStatus::kOk) ++counters_.ok_ranges;
  }
  if (sink_ == nullptr || !sink_->accepting_reports() || !r.has_ranges) return;
  uwb_v1_UplinkMessage m = uwb_v1_UplinkMessage_init_zero;
  m.which_item = uwb_v1_UplinkMessage_anchor_range_report_tag;
  uwb_v1_AnchorRangeReport& ar = m.item.anchor_range_report;
  ar.run_id = plan_.run_id;
  ar.round = counters_.slots;
  ar.measurements_count = static_cast<pb_size_t>(r.count);
  for (size_t i = 0; i < r.count; ++i) {
    const RangeSample& s = r.samples[i];
    uwb_v1_RangeMeasurement& o = ar.measurements[i];
    o.anchor_id = s.anchor;
    o.range_m = static_cast<float>(s.range_m);
    o.tof_ticks = static_cast<int64_t>(std::llround(s.tof_ticks));
    o.rx_dbm = s.rx_dbm;
    o.fp_dbm = s.fp_dbm;
    o.clock_offset_ppm = s.clock_offset_ppm;
    switch (s.status) {
      case SampleStatus::kOk: o.status = uwb_v1_RangeStatus_RANGE_STATUS_OK; break;
      case SampleStatus::kTimeout: o.status = uwb_v1_RangeStatus_RANGE_STATUS_TIMEOUT; break;
      case SampleStatus::kRxError: o.status = uwb_v1_RangeStatus_RANGE_STATUS_RX_ERROR; break;
      case SampleStatus::kImplausible: o.status = uwb_v1_RangeStatus_RANGE_STATUS_IMPLAUSIBLE; break;
    }
  }
  // Ignored: best effort like a tag's RangeReport; a lost report costs that slot's ranges only.
  if (sink_->Queue(m).ok()) ++counters_.reports;
  sink_->Flush().IgnoreError();
}

}  // namespace uwb
