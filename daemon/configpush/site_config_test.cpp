#include "daemon/configpush/site_config.h"
#include "daemon/configpush/board_acceptance.h"

#include <gtest/gtest.h>

#include "tests/support/status_util.h"

#include <cmath>
#include <memory>

#include "firmware/app/board_config.h"

namespace uwb {
namespace {

TEST(SiteConfig, JsonRoundTripAndPartialUpdate) {
  SiteSettings s;
  s.method = TdmaMethod::kDsTwr;
  s.rate_hz = 5;
  s.filter.range_sigma_m = Scalar(0.2);
  SiteSettings back;
  std::string error;
  ASSERT_TRUE(testing::OkOr(SiteSettingsFromJson(SiteSettingsToJson(s), &back), &error)) << error;
  EXPECT_EQ(back.method, TdmaMethod::kDsTwr);
  EXPECT_DOUBLE_EQ(back.rate_hz, 5);
  EXPECT_NEAR(back.filter.range_sigma_m, 0.2, 1e-6);
  ASSERT_TRUE(testing::OkOr(SiteSettingsFromJson(R"({"filter":{"mode":"fixed_height","fixed_height_m":1.1}})", &back), &error));
  EXPECT_EQ(back.filter.mode, FilterMode::kFixedHeight);
  EXPECT_EQ(back.method, TdmaMethod::kDsTwr);  // untouched
}

TEST(SiteConfig, BadJsonAndBadValuesAreRefusedAndKeepTheOld) {
  SiteSettings s;
  std::string error;
  EXPECT_FALSE(testing::OkOr(SiteSettingsFromJson("{", &s), &error));
  EXPECT_FALSE(testing::OkOr(SiteSettingsFromJson(R"({"method":"magic"})", &s), &error));
  EXPECT_FALSE(testing::OkOr(SiteSettingsFromJson(R"({"filter":{"range_sigma_m":-1}})", &s), &error));
  EXPECT_NE(error.find("filter"), std::string::npos);
  EXPECT_FALSE(testing::OkOr(SiteSettingsFromJson(R"({"rate_hz":"fast"})", &s), &error));
  EXPECT_NEAR(s.filter.range_sigma_m, 0.10, 1e-6);
}

TEST(SiteConfig, BuildsPushWithPlanAndPerDeviceSlot) {
  SiteSettings s;
  std::vector<ConfigAnchor> anchors{{2, 0.81, 3.63, 3.01, 16400, 0}, {3, 0.81, 6.38, 3.01, 16390, 0.05f}};
  TdmaPlan plan;
  const v1::ConfigPush site = BuildSiteConfig(s, anchors, 3, {}, &plan);
  ASSERT_EQ(site.anchors_size(), 2);
  EXPECT_EQ(site.anchors(1).id(), 3u);
  EXPECT_EQ(site.anchors(1).antenna_delay_ticks(), 16390u);
  EXPECT_EQ(site.revision(), 0u);
  EXPECT_EQ(site.schedule().slot_count(), 3u);
  EXPECT_EQ(site.schedule().superframe_period_us(), plan.superframe_period_us);
  EXPECT_EQ(site.phy().channel(), 5u);
  EXPECT_TRUE(site.filter().has_range_sigma_m());
  const v1::ConfigPush mine = ForDevice(site, 7, 2);
  EXPECT_EQ(mine.revision(), 7u);
  EXPECT_EQ(mine.schedule().slot_index(), 2u);
  EXPECT_EQ(ForDevice(site, 7, 9).schedule().slot_index(), 0u);
  // Deterministic bytes: the same inputs give the same revision content.
  EXPECT_EQ(site.SerializeAsString(), BuildSiteConfig(s, anchors, 3, {}).SerializeAsString());
  EXPECT_NE(site.SerializeAsString(), BuildSiteConfig(s, anchors, 4, {}).SerializeAsString());
  std::vector<ConfigAnchor> many(70, ConfigAnchor{});
  for (size_t i = 0; i < many.size(); ++i) many[i].short_address = uint16_t(i + 1);
  EXPECT_EQ(BuildSiteConfig(s, many, 1, {}).anchors_size(), 64) << "a board's table: kMaxSiteAnchors";
}

}  // namespace
}  // namespace uwb

namespace uwb {
namespace {

// Site bounds travel in the push: 24 anchors and 16 vertices (the largest site config) encode within
// the nanopb bound, decode on the board side (nanopb) to the same floats, and the board accepts them.
TEST(SiteConfig, BoundsWithSixteenVerticesRoundTripToTheBoardAtTheMaximalSize) {
  std::vector<ConfigAnchor> anchors;
  for (uint16_t i = 0; i < 24; ++i) anchors.push_back({uint16_t(0xFFF0 - i), -9999.5, 9999.25, -9999.125, 65535, -9.5f});
  SiteBounds b;
  b.vertex_count = 16;
  for (size_t i = 0; i < 16; ++i) {
    const double a = 2 * M_PI * double(i) / 16;
    b.vertices[i] = Vector2(-9000 + 500.123456789 * std::cos(a), 9000 + 500.123456789 * std::sin(a));
  }
  b.has_height = true;
  b.z_min_m = -0.25;
  b.z_max_m = 3.1;
  ASSERT_TRUE(b.Validate().ok());
  SiteSettings s;
  s.report_rate_hz = 999.5f;
  const v1::ConfigPush push = ForDevice(BuildSiteConfig(s, anchors, 200, b), 0xFFFFFFFFu, 199);
  ASSERT_EQ(push.bounds().floor_size(), 16);
  EXPECT_EQ(push.bounds().floor(5).x_m(), float(b.vertices[5].x()));
  const std::string bytes = push.SerializeAsString();
  RecordProperty("site_config_push_bytes", int(bytes.size()));
  EXPECT_LE(bytes.size(), kMaxConfigPushBytes);
  EXPECT_GT(bytes.size(), 1000u);
  EXPECT_TRUE(BoardAcceptance(push).ok()) << BoardAcceptance(push).message();

  auto decoded = std::make_unique<uwb_v1_ConfigPush>();
  ASSERT_TRUE(DecodeConfigPush(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()),
                               decoded.get())
                  .ok());
  ASSERT_TRUE(decoded->has_bounds);
  SiteBounds board;
  ASSERT_TRUE(BoundsFromPush(decoded->bounds, &board).ok());
  ASSERT_EQ(board.vertex_count, 16u);
  for (size_t i = 0; i < 16; ++i) {
    EXPECT_EQ(board.vertices[i].x(), double(float(b.vertices[i].x()))) << i;
    EXPECT_EQ(board.vertices[i].y(), double(float(b.vertices[i].y()))) << i;
  }
  EXPECT_TRUE(board.has_height);
  EXPECT_EQ(board.z_max_m, double(3.1f));
  // And the gateway side (protoc) reads its own bytes back the same.
  v1::ConfigPush back;
  ASSERT_TRUE(back.ParseFromString(bytes));
  EXPECT_EQ(back.SerializeAsString(), bytes);
  EXPECT_FLOAT_EQ(back.bounds().z_min_m(), -0.25f);

  // No bounds: the field is absent, and the bytes are those of a config without bounds.
  const v1::ConfigPush none = BuildSiteConfig(s, anchors, 200, SiteBounds{});
  EXPECT_FALSE(none.has_bounds());
  // A floor without a height range: no z in the push.
  SiteBounds floor_only = b;
  floor_only.has_height = false;
  const v1::ConfigPush f = BuildSiteConfig(s, anchors, 200, floor_only);
  EXPECT_FALSE(f.bounds().has_z_min_m());
  EXPECT_FALSE(f.bounds().has_z_max_m());
}

// The boards' own check decides what site settings the gateway accepts (daemon/configpush/board_acceptance.h).
TEST(BoardAcceptance, SiteConfigsTheBoardsWouldRefuseAreNamed) {
  const std::vector<ConfigAnchor> anchors = {{2, 0, 0, 2.5, 16385, 0}, {3, 5, 0, 2.5, 16385, 0}, {4, 0, 5, 2.5, 16385, 0}};
  TdmaPlan plan;
  SiteSettings ok;
  EXPECT_TRUE(BoardAcceptance(ForDevice(BuildSiteConfig(ok, anchors, 2, {}, &plan), 1, 0)).ok());
  SiteSettings fast_reports = ok;
  fast_reports.report_rate_hz = 5000;  // the JSON parser lets it through; boards take 0 .. 1000
  const Status s = BoardAcceptance(ForDevice(BuildSiteConfig(fast_reports, anchors, 2, {}, &plan), 1, 0));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("report_rate_hz"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace uwb
