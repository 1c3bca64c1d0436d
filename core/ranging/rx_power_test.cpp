#include "core/ranging/rx_power.h"

#include <gtest/gtest.h>

#include <cmath>

namespace uwb {
namespace {

RxDiagnostics Unit() {
  // Chosen so the first-path log term is exactly 0 dB: F1 = 400 raw = 100.0 and N = 100.
  RxDiagnostics d;
  d.fp_ampl1_raw = 400;
  d.preamble_acc_count = 100;
  d.cir_power = 1;
  return d;
}

TEST(RxPowerTest, FirstPathLevel) {
  RxDiagnostics d = Unit();
  Result<double> fp = FirstPathLevelDbm(d);
  ASSERT_TRUE(fp.ok());
  EXPECT_NEAR(*fp, -121.7, 1e-9);
  // Three equal amplitudes: +10 log10(3).
  d.fp_ampl2_raw = 400;
  d.fp_ampl3_raw = 400;
  EXPECT_NEAR(*FirstPathLevelDbm(d), -121.7 + 4.771212547, 1e-6);
  // DGC adds 6 dB per step; PRF16 uses A = 113.8.
  d.dgc_decision = 2;
  d.prf = Prf::k16MHz;
  EXPECT_NEAR(*FirstPathLevelDbm(d), -113.8 + 4.771212547 + 12.0, 1e-6);
}

TEST(RxPowerTest, ReceivedLevel) {
  RxDiagnostics d;
  d.preamble_acc_count = 2048;  // N^2 = 2^22
  d.cir_power = 2;              // C * 2^21 / N^2 = 1 on C0 silicon
  d.fp_ampl1_raw = 4;
  EXPECT_NEAR(*ReceivedLevelDbm(d), -121.7, 1e-9);
  d.cir_power = 20;
  EXPECT_NEAR(*ReceivedLevelDbm(d), -111.7, 1e-9);
  d.c0_silicon = false;  // K = 2^17: 16 times less, -12.04 dB
  EXPECT_NEAR(*ReceivedLevelDbm(d), -111.7 - 12.041199827, 1e-6);
}

TEST(RxPowerTest, NlosIndicator) {
  RxDiagnostics d;
  d.preamble_acc_count = 2048;
  d.cir_power = 200;            // received: 10 log10(100) - 121.7 = -101.7
  d.fp_ampl1_raw = 4 * 2048;    // first path: 10 log10(2048^2 / 2048^2) - 121.7 = -121.7
  const Result<double> gap = ReceivedMinusFirstPathDb(d);
  ASSERT_TRUE(gap.ok());
  EXPECT_NEAR(*gap, 20.0, 1e-9);
  d.dgc_decision = 3;  // DGC cancels in the difference
  EXPECT_NEAR(*ReceivedMinusFirstPathDb(d), 20.0, 1e-9);
}

TEST(RxPowerTest, RejectsBadDiagnostics) {
  RxDiagnostics d = Unit();
  d.preamble_acc_count = 0;
  EXPECT_EQ(FirstPathLevelDbm(d).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ReceivedLevelDbm(d).status().code(), StatusCode::kInvalidArgument);
  d = Unit();
  d.cir_power = 0;
  EXPECT_EQ(ReceivedLevelDbm(d).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ReceivedMinusFirstPathDb(d).status().code(), StatusCode::kInvalidArgument);
  d = Unit();
  d.fp_ampl1_raw = 0;
  EXPECT_EQ(FirstPathLevelDbm(d).status().code(), StatusCode::kInvalidArgument);
  d = Unit();
  d.dgc_decision = 8;
  EXPECT_EQ(FirstPathLevelDbm(d).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace uwb
