#include "firmware/sim/airtime.h"

#include <gtest/gtest.h>

#include <cmath>

namespace uwb::sim {
namespace {

hal::PhyConfig FactsPhy(uint16_t plen) {
  hal::PhyConfig phy;  // 6.8 Mb/s, PRF64, 8-symbol SFD, standard PHR, no STS
  phy.preamble_length = plen;
  return phy;
}

// The examples of shared/reference/dw3000-facts.md, to the 0.1 us they are quoted with.
TEST(FrameAirtime, ReproducesFactsExamples) {
  EXPECT_NEAR(FrameAirtime(FactsPhy(64), 12).total_s * 1e6, 113.3, 0.05);
  EXPECT_NEAR(FrameAirtime(FactsPhy(128), 12).total_s * 1e6, 178.4, 0.05);
  EXPECT_NEAR(FrameAirtime(FactsPhy(64), 30).total_s * 1e6, 131.7, 0.05);
  EXPECT_NEAR(FrameAirtime(FactsPhy(128), 30).total_s * 1e6, 196.9, 0.05);
  EXPECT_NEAR(FrameAirtime(FactsPhy(64), 12).shr_s * 1e6, 73.3, 0.05);
  EXPECT_NEAR(FrameAirtime(FactsPhy(128), 12).shr_s * 1e6, 138.4, 0.05);
}

TEST(FrameAirtime, RmarkerIsEndOfSfdAndPartsAddUp) {
  const FrameTiming t = FrameAirtime(FactsPhy(128), 20);
  EXPECT_EQ(t.rmarker_ps, std::llround(136.0 * 508.0 / kChipRateHz * 1e12));
  EXPECT_DOUBLE_EQ(t.total_s, t.shr_s + t.phr_s + t.data_s + t.sts_s);
}

TEST(FrameAirtime, ReedSolomonParityPerBlockOf330Bits) {
  // 41 bytes = 328 bits: one parity block; 42 bytes = 336 bits: two.
  const hal::PhyConfig phy = FactsPhy(64);
  const double one_byte = 8.0 * 64.0 / kChipRateHz;
  EXPECT_NEAR(FrameAirtime(phy, 41).data_s, (328 + 48) * 64.0 / kChipRateHz, 1e-12);
  EXPECT_NEAR(FrameAirtime(phy, 42).data_s - FrameAirtime(phy, 41).data_s,
              one_byte + 48.0 * 64.0 / kChipRateHz, 1e-12);
}

TEST(FrameAirtime, SlowRatesLongSfdPrf16AndSts) {
  hal::PhyConfig phy = FactsPhy(128);
  phy.data_rate = hal::DataRate::k850kbps;
  // 12 bytes: 144 RS bits at 512 chips.
  EXPECT_NEAR(FrameAirtime(phy, 12).data_s, 144 * 512.0 / kChipRateHz, 1e-12);
  hal::PhyConfig fast_phr = FactsPhy(128);
  fast_phr.phr_rate = hal::PhrRate::kDataRate;
  EXPECT_NEAR(FrameAirtime(fast_phr, 12).phr_s, 21 * 64.0 / kChipRateHz, 1e-12);
  hal::PhyConfig sfd16 = FactsPhy(128);
  sfd16.sfd = hal::SfdType::kDecawave16;
  EXPECT_NEAR(FrameAirtime(sfd16, 12).shr_s - FrameAirtime(FactsPhy(128), 12).shr_s,
              8 * 508.0 / kChipRateHz, 1e-12);
  hal::PhyConfig prf16 = FactsPhy(128);
  prf16.prf = hal::Prf::k16MHz;
  prf16.preamble_code = 3;
  EXPECT_NEAR(FrameAirtime(prf16, 12).shr_s, 136 * 496.0 / kChipRateHz, 1e-12);
  hal::PhyConfig sts = FactsPhy(64);
  sts.sts_length = 64;
  EXPECT_NEAR(FrameAirtime(sts, 12).sts_s, 64 * 508.0 / kChipRateHz, 1e-12);
}

TEST(ValidatePhy, RejectsUnsupported) {
  EXPECT_TRUE(ValidatePhy(hal::PhyConfig{}).ok());
  hal::PhyConfig p;
  p.channel = 2;
  EXPECT_EQ(ValidatePhy(p).code(), StatusCode::kInvalidArgument);
  p = {};
  p.preamble_length = 100;
  EXPECT_FALSE(ValidatePhy(p).ok());
  p = {};
  p.preamble_code = 3;  // a PRF16 code at PRF64
  EXPECT_FALSE(ValidatePhy(p).ok());
  p = {};
  p.sts_length = 20;
  EXPECT_FALSE(ValidatePhy(p).ok());
}

}  // namespace
}  // namespace uwb::sim
