// RangeStatusOf: every SampleStatus reaches the wire as the RangeStatus it means, whatever the
// numbers of the two enums are.
#include "firmware/app/tag_app.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(RangeStatusOf, MapsEverySampleStatusByMeaning) {
  EXPECT_EQ(RangeStatusOf(SampleStatus::kOk, false), uwb_v1_RangeStatus_RANGE_STATUS_OK);
  EXPECT_EQ(RangeStatusOf(SampleStatus::kOk, true), uwb_v1_RangeStatus_RANGE_STATUS_NLOS_SUSPECTED);
  EXPECT_EQ(RangeStatusOf(SampleStatus::kTimeout, false), uwb_v1_RangeStatus_RANGE_STATUS_TIMEOUT);
  EXPECT_EQ(RangeStatusOf(SampleStatus::kRxError, false), uwb_v1_RangeStatus_RANGE_STATUS_RX_ERROR);
  EXPECT_EQ(RangeStatusOf(SampleStatus::kImplausible, false), uwb_v1_RangeStatus_RANGE_STATUS_IMPLAUSIBLE);
  // NLOS suspicion only qualifies a measured range; a lost one stays lost.
  EXPECT_EQ(RangeStatusOf(SampleStatus::kTimeout, true), uwb_v1_RangeStatus_RANGE_STATUS_TIMEOUT);
  EXPECT_EQ(RangeStatusOf(SampleStatus::kRxError, true), uwb_v1_RangeStatus_RANGE_STATUS_RX_ERROR);
}

}  // namespace
}  // namespace uwb
