#include <gtest/gtest.h>

#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::FakeClock;
using testing_util::MakeAnchor;
using testing_util::MustOpen;
using testing_util::TempDir;

TEST(StoreConfig, RevisionsAreMonotonicAndKeepTheirBytes) {
  TempDir dir;
  FakeClock clock;
  const std::string path = dir.File("s.db");
  const std::vector<uint8_t> blob = {0x08, 0x00, 0x12, 0xFF, 0x00, 0x7F};  // embedded zeros
  int64_t last = 0;
  {
    auto store = MustOpen(path, clock.Options());
    ASSERT_TRUE(store);
    EXPECT_EQ(store->LatestConfigRevision().status().code(), StatusCode::kNotFound);
    for (int i = 0; i < 5; ++i) {
      auto rev = store->CreateConfigRevision(blob, R"({"anchors": 4})", "op", "survey edit");
      ASSERT_TRUE(rev.ok()) << rev.status().ToString();
      EXPECT_GT(*rev, last);
      last = *rev;
    }
    EXPECT_EQ(store->CreateConfigRevision(blob, "{not json", "op", "x").status().code(),
              StatusCode::kInvalidArgument);
    auto empty = store->CreateConfigRevision({}, "{}", "op", "empty config");
    ASSERT_TRUE(empty.ok());
    last = *empty;
    EXPECT_TRUE(store->GetConfigRevision(last)->config.empty());
  }
  auto store = MustOpen(path, clock.Options());
  ASSERT_TRUE(store);
  auto latest = store->LatestConfigRevision();
  ASSERT_TRUE(latest.ok());
  EXPECT_EQ(latest->revision, last);
  auto first = store->GetConfigRevision(1);
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(first->config, blob);
  EXPECT_EQ(first->summary_json, R"({"anchors": 4})");
  EXPECT_EQ(first->who, "op");
  EXPECT_EQ(first->reason, "survey edit");
  EXPECT_EQ(first->created_at_ms, clock.now->load());
  EXPECT_EQ(store->GetConfigRevision(999).status().code(), StatusCode::kNotFound);
  auto next = store->CreateConfigRevision(blob, "{}", "op", "after reopen");
  ASSERT_TRUE(next.ok());
  EXPECT_EQ(*next, last + 1);
}

TEST(StoreConfig, Settings) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->SetSetting("schedule", R"({"superframe_ms": 100})", "op").ok());
  ASSERT_TRUE(store->SetSetting("filter", R"({"gate": 3.5})", "op").ok());
  ASSERT_TRUE(store->SetSetting("schedule", R"({"superframe_ms": 50})", "bob").ok());
  auto s = store->GetSetting("schedule");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->value_json, R"({"superframe_ms": 50})");
  EXPECT_EQ(s->who, "bob");
  EXPECT_EQ(store->ListSettings()->size(), 2u);
  EXPECT_EQ(store->SetSetting("x", "nope", "op").code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(store->GetSetting("missing").status().code(), StatusCode::kNotFound);
}

TEST(StoreSites, CrudFloorPlanAndAnchorLink) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  int64_t site_id = 0;
  const std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', 0, 1, 2, 3};
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    SiteFields f{"Lab", 50.0, 120.0, 80.0, 0.1, {}, {}, {}};
    auto site = store->CreateSite(f);
    ASSERT_TRUE(site.ok()) << site.status().ToString();
    site_id = site->id;
    EXPECT_FALSE(site->floor_plan_mime.has_value());
    EXPECT_EQ(store->CreateSite(f).status().code(), StatusCode::kAlreadyExists);
    SiteFields bad = f;
    bad.name = "Other";
    bad.scale_px_per_m = 0;
    auto bad_scale = store->CreateSite(bad);
    EXPECT_EQ(bad_scale.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(bad_scale.status().message()).find("scale_px_per_m"), std::string::npos);

    EXPECT_EQ(store->GetFloorPlan(site_id).status().code(), StatusCode::kNotFound);
    EXPECT_EQ(store->SetFloorPlan(site_id, {"text/plain", png}).code(),
              StatusCode::kInvalidArgument);
    ASSERT_TRUE(store->SetFloorPlan(site_id, {"image/png", png}).ok());
    f.scale_px_per_m = 40;
    auto updated = store->UpdateSite(site_id, f, BoundsUpdate::kReplace);
    ASSERT_TRUE(updated.ok());
    EXPECT_DOUBLE_EQ(updated->fields.scale_px_per_m, 40);
    EXPECT_EQ(updated->floor_plan_bytes, static_cast<int64_t>(png.size()));

    AnchorFields a = MakeAnchor("A1", 0, 0, 2);
    a.site_id = site_id;
    ASSERT_TRUE(store->AddAnchor(a, "t").ok());
  }
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  auto plan = store->GetFloorPlan(site_id);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(plan->mime, "image/png");
  EXPECT_EQ(plan->bytes, png);
  auto site = store->GetSite(site_id);
  ASSERT_TRUE(site.ok());
  EXPECT_EQ(site->fields.name, "Lab");
  EXPECT_DOUBLE_EQ(site->fields.origin_x_px, 120.0);
  EXPECT_DOUBLE_EQ(site->fields.rotation_rad, 0.1);
  EXPECT_EQ(store->ListSites()->size(), 1u);
  // Deleting the site keeps the anchor and clears its site (foreign keys are ON).
  ASSERT_TRUE(store->DeleteSite(site_id).ok());
  EXPECT_EQ(store->DeleteSite(site_id).code(), StatusCode::kNotFound);
  auto a = store->GetAnchor("A1");
  ASSERT_TRUE(a.ok());
  EXPECT_FALSE(a->fields.site_id.has_value());
}

}  // namespace
}  // namespace uwb
