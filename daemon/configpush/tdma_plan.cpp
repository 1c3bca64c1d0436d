#include "daemon/configpush/tdma_plan.h"

#include "firmware/app/tdma.h"

#include <algorithm>
#include <cmath>

namespace uwb {

double FrameAirtimeUs(const TdmaPhy& phy, uint32_t payload_bytes) {
  const double symbol_us = phy.prf_64 ? 1.0177 : 0.9935;
  const double preamble_us = double(phy.preamble_length + phy.sfd_symbols) * symbol_us;
  const double phr_us = 21.0 / 0.85;  // PHR at 850 kb/s (standard PHR rate)
  const double rate_mbps = phy.data_rate_6m8 ? 6.81 : 0.85;
  // Payload plus Reed-Solomon parity (48 bits per 330-bit block).
  const double bits = double(payload_bytes) * 8.0 * (1.0 + 48.0 / 330.0);
  return preamble_us + phr_us + bits / rate_mbps;
}

TdmaPlan PlanTdma(const TdmaInput& in) {
  const uint32_t n = std::max<uint32_t>(in.anchor_count, 1);
  uint32_t frames = 0;
  switch (in.method) {
    case TdmaMethod::kOneToManyDsTwr: frames = 2 + n; break;
    case TdmaMethod::kDsTwr: frames = 3 * n; break;
    case TdmaMethod::kSsTwr: frames = 2 * n; break;
  }
  RangingMethod firmware_method = RangingMethod::kOneToManyDsTwr;
  switch (in.method) {
    case TdmaMethod::kOneToManyDsTwr: firmware_method = RangingMethod::kOneToManyDsTwr; break;
    case TdmaMethod::kDsTwr: firmware_method = RangingMethod::kDsTwr; break;
    case TdmaMethod::kSsTwr: firmware_method = RangingMethod::kSsTwr; break;
  }
  const double round_us = double(ExchangeDurationUs(firmware_method, TwrTiming{}, n));
  const double exchange_us = std::max(round_us, double(frames) * FrameAirtimeUs(in.phy)) + in.guard_us;
  uint32_t slot = static_cast<uint32_t>(std::ceil(exchange_us / 100.0)) * 100;
  slot = std::max(slot, in.min_slot_us);
  TdmaPlan p;
  p.slot_length_us = slot;
  p.slot_count = std::max<uint32_t>(in.tag_count, 1);
  const double wanted_us = in.target_rate_hz > 0 ? 1e6 / in.target_rate_hz : 0;
  const double period = std::max<double>(double(slot) * p.slot_count, wanted_us);
  p.superframe_period_us = static_cast<uint32_t>(std::clamp(period, 1000.0, 10'000'000.0));
  if (uint64_t(p.slot_length_us) * p.slot_count > p.superframe_period_us) {
    // 10 s cap with very many tags: shrink slots to fit (never below 500 us, the firmware minimum).
    p.slot_length_us = std::max<uint32_t>(500, p.superframe_period_us / p.slot_count);
  }
  p.achieved_rate_hz = 1e6 / double(p.superframe_period_us);
  return p;
}

}  // namespace uwb
