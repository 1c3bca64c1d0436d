// Built against uwb_core and uwb_core_mcu (float Scalar, no exceptions): the limits are the same.
#include "core/geometry/anchor_limits.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace uwb {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::nan("");

TEST(AnchorLimits, CoordinatesUpTo10KmInclusive) {
  for (double v : {0.0, -0.0, 1.5, kMaxAnchorCoordinateM, -kMaxAnchorCoordinateM, 5e-324}) {
    EXPECT_TRUE(CheckAnchorCoordinate(v).ok()) << v;
  }
  for (double v : {std::nextafter(kMaxAnchorCoordinateM, kInf), -std::nextafter(kMaxAnchorCoordinateM, kInf),
                   1e308, -1e308, std::numeric_limits<double>::max()}) {
    const Status s = CheckAnchorCoordinate(v);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << v;
    EXPECT_STREQ(s.message(), "beyond 10 km (|value| <= 10000 m)");
  }
  for (double v : {kNaN, kInf, -kInf}) {
    EXPECT_STREQ(CheckAnchorCoordinate(v).message(), "not a finite number") << v;
  }
}

TEST(AnchorLimits, AntennaDelayAndRangeBias) {
  EXPECT_TRUE(CheckAnchorAntennaDelay(0).ok());
  EXPECT_TRUE(CheckAnchorAntennaDelay(65535).ok());
  EXPECT_FALSE(CheckAnchorAntennaDelay(65536).ok());
  EXPECT_FALSE(CheckAnchorAntennaDelay(UINT64_MAX).ok());
  EXPECT_TRUE(CheckAnchorRangeBias(10).ok());
  EXPECT_TRUE(CheckAnchorRangeBias(-10).ok());
  EXPECT_FALSE(CheckAnchorRangeBias(std::nextafter(10.0, 11.0)).ok());
  EXPECT_FALSE(CheckAnchorRangeBias(kNaN).ok());
}

TEST(AnchorLimits, ShortAddresses) {
  EXPECT_FALSE(CheckShortAddress(0).ok());
  EXPECT_TRUE(CheckShortAddress(1).ok());
  EXPECT_TRUE(CheckShortAddress(0xFFFE).ok());
  EXPECT_FALSE(CheckShortAddress(0xFFFF).ok());
  EXPECT_FALSE(CheckShortAddress(0x10000).ok());
}

TEST(AnchorLimits, AllValuesNameTheFirstFieldAtFault) {
  AnchorValues v;
  v.x_m = kMaxAnchorCoordinateM;
  v.y_m = -kMaxAnchorCoordinateM;
  v.z_m = 3;
  v.antenna_delay_ticks = 65535;
  v.range_bias_m = -10;
  EXPECT_TRUE(CheckAnchorValues(v).ok());
  AnchorValues bad = v;
  bad.y_m = 1e308;
  bad.range_bias_m = kNaN;
  AnchorVerdict r = CheckAnchorValues(bad);
  EXPECT_EQ(r.field, AnchorField::kY);
  EXPECT_STREQ(r.status.message(), "y_m: beyond 10 km (|y_m| <= 10000 m)");
  bad = v;
  bad.z_m = -kInf;
  EXPECT_STREQ(CheckAnchorValues(bad).status.message(), "z_m: not a finite number");
  bad = v;
  bad.antenna_delay_ticks = 70000;
  r = CheckAnchorValues(bad);
  EXPECT_EQ(r.field, AnchorField::kAntennaDelay);
  EXPECT_STREQ(AnchorFieldName(r.field), "antenna_delay_ticks");
  bad = v;
  bad.range_bias_m = 10.5;
  r = CheckAnchorValues(bad);
  EXPECT_EQ(r.field, AnchorField::kRangeBias);
  EXPECT_STREQ(r.status.message(), "range_bias_m: beyond 10 m (|range_bias_m| <= 10 m)");
}

// The ConfigPush narrows to float: a double within the limits is within them as a float too.
TEST(AnchorLimits, NarrowingToFloatKeepsAnAcceptedValueAccepted) {
  for (double v : {kMaxAnchorCoordinateM, std::nextafter(kMaxAnchorCoordinateM, 0.0), 9999.99999999,
                   -kMaxAnchorCoordinateM}) {
    ASSERT_TRUE(CheckAnchorCoordinate(v).ok());
    EXPECT_TRUE(CheckAnchorCoordinate(static_cast<float>(v)).ok()) << v;
  }
}

}  // namespace
}  // namespace uwb
