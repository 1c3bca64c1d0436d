// SplitConfigPush (config_parts.h): a push that fits one datagram travels as it is, a larger one
// as parts that each fit, which the board's assembly (firmware/app/config_assembly.h) turns back
// into the same table.
#include "daemon/configpush/config_parts.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "core/protocol/frame_seal.h"
#include "daemon/configpush/board_acceptance.h"
#include "daemon/configpush/calibration_plan.h"
#include "daemon/configpush/site_config.h"
#include "firmware/app/config_assembly.h"

namespace uwb {
namespace {

// `n` anchors of the widest values and 16 bounds vertices, revision and slot at their widest.
v1::ConfigPush WidestPush(size_t n, bool with_plan) {
  std::vector<ConfigAnchor> anchors;
  for (size_t i = 0; i < n; ++i) {
    anchors.push_back({uint16_t(0xFFF0 - i), -9999.5 + double(i), 9999.25, -9999.125, 65535, -9.5f});
  }
  SiteBounds b;
  b.vertex_count = 16;
  for (size_t i = 0; i < 16; ++i) {
    const double a = 2 * M_PI * double(i) / 16;
    b.vertices[i] = Vector2(-9000 + 500.123456789 * std::cos(a), 9000 + 500.123456789 * std::sin(a));
  }
  b.has_height = true;
  b.z_min_m = -0.25;
  b.z_max_m = 3.1;
  SiteSettings s;
  s.report_rate_hz = 999.5f;
  v1::ConfigPush site = BuildSiteConfig(s, anchors, 20, b);
  if (with_plan) {
    CalibrationPlanRequest r;
    r.run_id = 0xFFFFFFFFu;
    r.rounds = 1000;
    EXPECT_TRUE(AddCalibrationPlan(r, &site).ok());
  }
  return ForDevice(site, 0xFFFFFFFFu, 19);
}

TEST(ConfigParts, ASmallPushTravelsAsItIs) {
  const v1::ConfigPush push = WidestPush(24, true);
  const auto parts = SplitConfigPush(push);
  ASSERT_TRUE(parts.ok()) << parts.status().ToString();
  ASSERT_EQ(parts->size(), 1u);
  EXPECT_EQ((*parts)[0].SerializeAsString(), push.SerializeAsString()) << "no part fields: as before";
  EXPECT_NE(push.calibration().initiator_mask(), 0u);
  EXPECT_TRUE(push.calibration().initiator_bits().empty()) << "24 anchors: the mask";
}

// The largest push: 64 anchors, 16 vertices, a plan naming all 64: 3 parts, each within one
// sealed datagram, settings in part 0 only; the board's assembly gives back all 64 and accepts it.
TEST(ConfigParts, SixtyFourAnchorsWithAPlanSplitIntoPartsThatFitAndAssemble) {
  const v1::ConfigPush push = WidestPush(64, true);
  ASSERT_EQ(push.calibration().initiator_bits().size(), 8u);
  EXPECT_EQ(push.calibration().initiator_mask(), 0u);
  const auto parts = SplitConfigPush(push);
  ASSERT_TRUE(parts.ok()) << parts.status().ToString();
  ASSERT_EQ(parts->size(), 3u);
  size_t offset = 0;
  for (size_t i = 0; i < parts->size(); ++i) {
    const v1::ConfigPush& p = (*parts)[i];
    EXPECT_EQ(p.part(), i);
    EXPECT_EQ(p.part_count(), 3u);
    EXPECT_EQ(p.anchors_offset(), offset);
    EXPECT_EQ(p.revision(), push.revision());
    EXPECT_LE(p.ByteSizeLong() + kDownlinkEnvelopeBytes, kMaxSealedPayloadBytes) << "part " << i;
    EXPECT_LE(p.anchors_size(), 24);
    EXPECT_EQ(p.has_schedule() && p.has_phy() && p.has_filter() && p.has_bounds() && p.has_calibration(), i == 0);
    offset += size_t(p.anchors_size());
    RecordProperty("part_" + std::to_string(i) + "_bytes", int(p.ByteSizeLong()));
  }
  EXPECT_EQ(offset, 64u);
  EXPECT_TRUE(BoardAcceptance(push).ok()) << BoardAcceptance(push).message();

  auto assembly = std::make_unique<ConfigAssembly>();
  auto decoded = std::make_unique<uwb_v1_ConfigPush>();
  bool complete = false;
  for (size_t i = parts->size(); i-- > 0;) {  // any order
    const std::string bytes = (*parts)[i].SerializeAsString();
    ASSERT_TRUE(DecodeConfigPush(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()),
                                 decoded.get())
                    .ok());
    ASSERT_TRUE(assembly->Add(*decoded, &complete).ok());
  }
  ASSERT_TRUE(complete);
  auto config = std::make_unique<BoardConfig>();
  ASSERT_TRUE(ConfigFromParts(assembly->head(), assembly->anchors(), BoardConfig{}, config.get()).ok());
  ASSERT_EQ(config->anchor_count, 64u);
  EXPECT_EQ(config->anchors[63].id, 0xFFF0 - 63);
  EXPECT_EQ(config->calibration.initiators, ~uint64_t{0});
}

TEST(ConfigParts, MoreThanSixtyFourAnchorsAreRefused) {
  v1::ConfigPush push = WidestPush(64, false);
  *push.add_anchors() = push.anchors(0);
  const auto parts = SplitConfigPush(push);
  ASSERT_FALSE(parts.ok());
  EXPECT_EQ(parts.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(parts.status().ToString().find("65 anchors, more than the 64"), std::string::npos) << parts.status().ToString();
}

}  // namespace
}  // namespace uwb
