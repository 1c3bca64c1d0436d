// The board's ConfigPush check against the shared anchor limits (core/geometry/anchor_limits.h):
// every anchor the gateway's check accepts, the board applies; what it refuses, the board refuses.
#include "firmware/app/board_config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "core/geometry/anchor_limits.h"

namespace uwb {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

uwb_v1_ConfigPush PushWith(const uwb_v1_AnchorConfig& anchor) {
  uwb_v1_ConfigPush p = uwb_v1_ConfigPush_init_zero;
  p.revision = 1;
  p.anchors_count = 2;
  p.anchors[0] = uwb_v1_AnchorConfig{1, 0, 0, 0, 16385, 0};
  p.anchors[1] = anchor;
  return p;
}

Status Apply(const uwb_v1_AnchorConfig& anchor) {
  BoardConfig out;
  return ConfigFromPush(PushWith(anchor), BoardConfig{}, &out);
}

TEST(BoardConfigAnchors, ValuesExactlyAtTheLimitsAreApplied) {
  const float c = static_cast<float>(kMaxAnchorCoordinateM);
  const float b = static_cast<float>(kMaxAnchorRangeBiasM);
  for (const uwb_v1_AnchorConfig& a :
       {uwb_v1_AnchorConfig{2, c, -c, c, kMaxAntennaDelayTicks, b},
        uwb_v1_AnchorConfig{2, -c, c, -c, 0, -b}, uwb_v1_AnchorConfig{0xFFFE, 0, 0, 0, 1, 0}}) {
    ASSERT_TRUE(CheckAnchorValues({a.x_m, a.y_m, a.z_m, a.antenna_delay_ticks, a.range_bias_m}).ok());
    BoardConfig out;
    const Status v = ConfigFromPush(PushWith(a), BoardConfig{}, &out);
    ASSERT_TRUE(v.ok()) << v.message();
    EXPECT_EQ(out.anchors[1].x_m, a.x_m);
    EXPECT_EQ(out.anchors[1].range_bias_m, a.range_bias_m);
  }
}

TEST(BoardConfigAnchors, BoardAndSharedCheckAgreeOnEveryCandidate) {
  const float c = static_cast<float>(kMaxAnchorCoordinateM);
  const float reals[] = {0.f, -0.f, 1.5f, 9.99f, 10.f, std::nextafter(10.f, 11.f), -10.5f, c,
                         std::nextafter(c, kInf), -std::nextafter(c, kInf), 1e30f, kInf, -kInf,
                         std::nanf(""), std::numeric_limits<float>::denorm_min()};
  const uint32_t delays[] = {0, 1, 16385, 65535, 65536, 0xFFFFFFFFu};
  int refused = 0;
  for (int field = 0; field < 5; ++field) {
    const size_t n = field == 3 ? std::size(delays) : std::size(reals);
    for (size_t i = 0; i < n; ++i) {
      uwb_v1_AnchorConfig a{2, 1, 2, 3, 16385, 0};
      switch (field) {
        case 0: a.x_m = reals[i]; break;
        case 1: a.y_m = reals[i]; break;
        case 2: a.z_m = reals[i]; break;
        case 3: a.antenna_delay_ticks = delays[i]; break;
        case 4: a.range_bias_m = reals[i]; break;
      }
      const AnchorVerdict shared = CheckAnchorValues({a.x_m, a.y_m, a.z_m, a.antenna_delay_ticks, a.range_bias_m});
      const Status board = Apply(a);
      EXPECT_EQ(shared.ok(), board.ok()) << "field " << field << " value " << i << ": " << board.message();
      if (!board.ok()) {
        ++refused;
        EXPECT_EQ(ConfigResultOf(board), uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
        EXPECT_EQ(std::string(board.message()).rfind(AnchorFieldName(shared.field), 0), 0u) << board.message();
      }
    }
  }
  EXPECT_GT(refused, 10);
}

// The ConfigAck result travels with the Status a board's check returns; every code has one.
TEST(BoardConfigVerdict, ResultOfEachStatus) {
  EXPECT_EQ(ConfigResultOf(Status::Ok()), uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_EQ(ConfigResultOf(Status(StatusCode::kInvalidArgument, "x")), uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_EQ(ConfigResultOf(Status(StatusCode::kFailedPrecondition, "x")), uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_EQ(ConfigResultOf(Status(StatusCode::kUnavailable, "x")), uwb_v1_ConfigResult_CONFIG_RESULT_UNSUPPORTED);
  uwb_v1_ConfigPush bad = uwb_v1_ConfigPush_init_zero;  // revision 0
  BoardConfig out;
  const Status v = ConfigFromPush(bad, BoardConfig{}, &out);
  EXPECT_EQ(ConfigResultOf(v), uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_STREQ(v.message(), "revision: must be > 0");
}

}  // namespace
}  // namespace uwb
