#include "firmware/sim/airtime.h"

#include <cmath>

namespace uwb::sim {
namespace {

bool ValidPreambleLength(uint16_t n) {
  switch (n) {
    case 32: case 64: case 128: case 256: case 512: case 1024: case 1536: case 2048: case 4096:
      return true;
    default:
      return false;
  }
}

}  // namespace

Status ValidatePhy(const hal::PhyConfig& phy) {
  if (phy.channel != 5 && phy.channel != 9) {
    return Status(StatusCode::kInvalidArgument, "channel must be 5 or 9");
  }
  if (!ValidPreambleLength(phy.preamble_length)) {
    return Status(StatusCode::kInvalidArgument, "preamble length not supported");
  }
  const bool prf64 = phy.prf == hal::Prf::k64MHz;
  if (prf64 ? (phy.preamble_code < 9 || phy.preamble_code > 24)
            : (phy.preamble_code < 1 || phy.preamble_code > 8)) {
    return Status(StatusCode::kInvalidArgument, "preamble code does not match the PRF");
  }
  if (phy.sts_length != 0 &&
      (phy.sts_length < 32 || phy.sts_length > 2048 || phy.sts_length % 8 != 0)) {
    return Status(StatusCode::kInvalidArgument, "STS length must be 0 or 32..2048, multiple of 8");
  }
  return Status::Ok();
}

FrameTiming FrameAirtime(const hal::PhyConfig& phy, size_t psdu_bytes) {
  const double c_sym = phy.prf == hal::Prf::k64MHz ? 508.0 : 496.0;
  const double n_sfd = phy.sfd == hal::SfdType::kDecawave16 ? 16.0 : 8.0;
  const double c_data = phy.data_rate == hal::DataRate::k6M8bps ? 64.0 : 512.0;
  const double c_phr = (phy.phr_rate == hal::PhrRate::kDataRate) ? c_data : 512.0;
  const double bits = 8.0 * static_cast<double>(psdu_bytes);
  const double n_rs = bits + 48.0 * std::ceil(bits / 330.0);

  FrameTiming t;
  t.shr_s = (static_cast<double>(phy.preamble_length) + n_sfd) * c_sym / kChipRateHz;
  t.phr_s = 21.0 * c_phr / kChipRateHz;
  t.data_s = n_rs * c_data / kChipRateHz;
  t.sts_s = static_cast<double>(phy.sts_length) * c_sym / kChipRateHz;
  t.total_s = t.shr_s + t.phr_s + t.data_s + t.sts_s;
  t.rmarker_ps = std::llround(t.shr_s * 1e12);
  t.total_ps = std::llround(t.total_s * 1e12);
  return t;
}

}  // namespace uwb::sim
