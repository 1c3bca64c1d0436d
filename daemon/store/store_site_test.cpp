// Site bounds in the store: written and read back with the site, replaced or kept by UpdateSite,
// refused (naming the field) without touching what is stored, and a v4 file (before bounds) upgraded.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "daemon/store/schema.h"
#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"
#include "tests/support/sqlite_util.h"

namespace uwb {
namespace {

using testing_util::MustOpen;
using testing_util::TempDir;

SiteBounds Lshape() {
  SiteBounds b;
  const double xy[][2] = {{0, 0}, {10.25, 0}, {10.25, 4}, {4, 4}, {4, 8.5}, {0, 8.5}};
  b.vertex_count = 6;
  for (size_t i = 0; i < 6; ++i) b.vertices[i] = Vector2(xy[i][0], xy[i][1]);
  b.has_height = true;
  b.z_min_m = -0.5;
  b.z_max_m = 3.1;
  return b;
}

void ExpectSameBounds(const SiteBounds& a, const SiteBounds& b) {
  ASSERT_EQ(a.vertex_count, b.vertex_count);
  for (size_t i = 0; i < a.vertex_count; ++i) EXPECT_EQ(a.vertices[i], b.vertices[i]) << i;
  EXPECT_EQ(a.has_height, b.has_height);
  if (a.has_height) {
    EXPECT_EQ(a.z_min_m, b.z_min_m);
    EXPECT_EQ(a.z_max_m, b.z_max_m);
  }
}

SiteFields Named(const std::string& name) {
  SiteFields f;
  f.name = name;
  f.scale_px_per_m = 50;
  return f;
}

TEST(StoreSiteBounds, StoredWithTheSiteAndReadBackAfterReopen) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  int64_t id = 0;
  {
    auto store = MustOpen(path);
    SiteFields f = Named("hall");
    f.bounds = Lshape();
    f.bounds.vertices[1] = Vector2(10.123456789012345, 0.1 + 0.2);  // full double precision survives
    auto site = store->CreateSite(f);
    ASSERT_TRUE(site.ok()) << site.status().ToString();
    id = site->id;
    ExpectSameBounds(site->fields.bounds, f.bounds);
    auto plain = store->CreateSite(Named("yard"));
    ASSERT_TRUE(plain.ok());
    EXPECT_TRUE(plain->fields.bounds.empty());
  }
  auto store = MustOpen(path);
  auto site = store->GetSite(id);
  ASSERT_TRUE(site.ok());
  EXPECT_EQ(site->fields.bounds.vertices[1].x(), 10.123456789012345);
  EXPECT_EQ(site->fields.bounds.vertices[1].y(), 0.1 + 0.2);
  EXPECT_EQ(site->fields.bounds.vertex_count, 6u);
  EXPECT_DOUBLE_EQ(site->fields.bounds.z_max_m, 3.1);
  auto list = store->ListSites();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].fields.bounds.vertex_count, 6u);
  EXPECT_TRUE((*list)[1].fields.bounds.empty());
}

TEST(StoreSiteBounds, UpdateKeepsOrReplacesTheBounds) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  SiteFields f = Named("hall");
  f.bounds = Lshape();
  const int64_t id = store->CreateSite(f)->id;

  SiteFields renamed = Named("hall 2");  // no bounds given
  auto kept = store->UpdateSite(id, renamed, BoundsUpdate::kKeep);
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->fields.name, "hall 2");
  ExpectSameBounds(kept->fields.bounds, Lshape());

  renamed.bounds = SiteBounds::Box(-1, -2, 3, 4);
  auto boxed = store->UpdateSite(id, renamed, BoundsUpdate::kReplace);
  ASSERT_TRUE(boxed.ok());
  ExpectSameBounds(store->GetSite(id)->fields.bounds, SiteBounds::Box(-1, -2, 3, 4));

  renamed.bounds = SiteBounds{};
  ASSERT_TRUE(store->UpdateSite(id, renamed, BoundsUpdate::kReplace).ok());
  EXPECT_TRUE(store->GetSite(id)->fields.bounds.empty());
}

TEST(StoreSiteBounds, BadBoundsAreRefusedNamingTheFieldAndNothingStoredIsLost) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  auto store = MustOpen(path);
  SiteFields f = Named("hall");
  f.bounds = Lshape();
  const int64_t id = store->CreateSite(f)->id;

  struct Case {
    const char* name;
    SiteBounds bounds;
    const char* message;
  };
  SiteBounds bow = SiteBounds::Box(0, 0, 4, 4);
  std::swap(bow.vertices[1], bow.vertices[2]);
  bow.vertices[3] = Vector2(0, 5);
  SiteBounds two = Lshape();
  two.vertex_count = 2;
  SiteBounds nan = Lshape();
  nan.vertices[3] = Vector2(std::nan(""), 1);
  SiteBounds far = Lshape();
  far.vertices[4] = Vector2(1, 2e4);
  SiteBounds upside = Lshape();
  upside.z_min_m = 5;
  SiteBounds flat = SiteBounds::Box(0, 0, 10, 0);
  // A thin triangle 9 km out: valid in double, flat once rounded to float (ulp ~1 mm there).
  SiteBounds narrow;
  narrow.vertex_count = 3;
  narrow.vertices[0] = Vector2(9000, 9000);
  narrow.vertices[1] = Vector2(9000.02, 9000);
  narrow.vertices[2] = Vector2(9000.01, 9000.0003);
  ASSERT_TRUE(narrow.Validate().ok());
  const Case cases[] = {
      {"crossing", bow, "site.bounds.floor: edges cross each other"},
      {"two vertices", two, "site.bounds.floor: 2 vertices, needs 0 (no floor bounds) or 3..16"},
      {"nan", nan, "site.bounds.floor[3].x_m: not a finite number"},
      {"far", far, "site.bounds.floor[4].y_m: beyond 10 km"},
      {"upside down", upside, "site.bounds.z_min_m: 5 is above z_max_m 3.1"},
      {"flat", flat, "site.bounds.floor: the polygon has (almost) no area"},
      {"narrow in float", narrow, "(after rounding to float, as the boards get it)"},
  };
  const std::string before = uwb::testing::FileBytes(path);
  for (const Case& c : cases) {
    SiteFields bad = Named("other");
    bad.bounds = c.bounds;
    auto created = store->CreateSite(bad);
    ASSERT_FALSE(created.ok()) << c.name;
    EXPECT_EQ(created.status().code(), StatusCode::kInvalidArgument) << c.name;
    EXPECT_NE(std::string(created.status().message()).find(c.message), std::string::npos)
        << c.name << ": " << created.status().message();
    bad.name = "hall";
    auto updated = store->UpdateSite(id, bad, BoundsUpdate::kReplace);
    ASSERT_FALSE(updated.ok()) << c.name;
    EXPECT_NE(std::string(updated.status().message()).find(c.message), std::string::npos) << c.name;
  }
  ExpectSameBounds(store->GetSite(id)->fields.bounds, Lshape());
  EXPECT_EQ(store->ListSites()->size(), 1u);
}

// A file as release v4 (before bounds) left it upgrades to v5: its sites keep everything and get no
// bounds; bounds can then be set.
TEST(StoreSiteBounds, MigratesAVersion4FileKeepingItsSites) {
  TempDir dir;
  const std::string path = dir.File("v4.db");
  std::string sql = "BEGIN;";
  for (int v = 0; v < 4; ++v) sql += Migrations()[size_t(v)].sql;
  sql += "PRAGMA user_version=4;"
         "INSERT INTO sites(id, name, floor_plan, floor_plan_mime, scale_px_per_m, origin_x_px, origin_y_px,"
         " rotation_rad, created_at_ms, updated_at_ms) VALUES(7, 'old hall', x'89504e47', 'image/png', 42.5, 10, 20,"
         " 0.5, 100, 200);"
         "INSERT INTO anchors(id, site_id, x_m, y_m, z_m, antenna_delay_ticks, created_at_ms, updated_at_ms)"
         " VALUES('A1', 7, 1, 2, 3, 16385, 10, 10);"
         "COMMIT;";
  uwb::testing::RawSql(path, sql);
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), kSchemaVersion);
  auto site = store->GetSite(7);
  ASSERT_TRUE(site.ok()) << site.status().ToString();
  EXPECT_EQ(site->fields.name, "old hall");
  EXPECT_DOUBLE_EQ(site->fields.scale_px_per_m, 42.5);
  EXPECT_EQ(site->floor_plan_bytes, 4);
  EXPECT_EQ(site->created_at_ms, 100);
  EXPECT_TRUE(site->fields.bounds.empty());
  EXPECT_EQ(*store->GetAnchor("A1")->fields.site_id, 7);
  SiteFields f = site->fields;
  f.bounds = Lshape();
  ASSERT_TRUE(store->UpdateSite(7, f, BoundsUpdate::kReplace).ok());
  ExpectSameBounds(store->GetSite(7)->fields.bounds, Lshape());
  EXPECT_EQ(store->GetSite(7)->floor_plan_bytes, 4);
}

// bounds_json edited by hand into something that is not valid bounds reads as "no bounds" (bounds
// must never block positioning by accident); JSON that is not JSON at all is refused by the column.
TEST(StoreSiteBounds, InvalidStoredBoundsReadAsNone) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  int64_t id = 0;
  {
    auto store = MustOpen(path);
    SiteFields f = Named("hall");
    f.bounds = Lshape();
    id = store->CreateSite(f)->id;
  }
  // A valid value written by hand is read (the format of docs/formats.md).
  uwb::testing::RawSql(path, "UPDATE sites SET bounds_json = '{\"floor\":[[0,0],[5,0],[0,5]],\"z_min_m\":1,"
                             "\"z_max_m\":2}' WHERE id = " + std::to_string(id));
  {
    auto store = MustOpen(path);
    const SiteBounds b = store->GetSite(id)->fields.bounds;
    EXPECT_EQ(b.vertex_count, 3u);
    EXPECT_EQ(b.vertices[1], Vector2(5, 0));
    EXPECT_TRUE(b.has_height);
    EXPECT_EQ(b.z_max_m, 2);
  }
  for (const char* bad : {"{\"floor\":[[0,0],[1,1]]}", "{\"floor\":[[0,0],[4,4],[4,0],[0,5]]}",
                          "{\"z_min_m\":1}", "{\"floor\":\"square\"}", "[1,2]"}) {
    uwb::testing::RawSql(path, std::string("UPDATE sites SET bounds_json = '") + bad + "' WHERE id = " + std::to_string(id));
    auto store = MustOpen(path);
    EXPECT_TRUE(store->GetSite(id)->fields.bounds.empty()) << bad;
  }
}

}  // namespace
}  // namespace uwb
