// The site's radio layout (walls, obstacles) in the store: written and read back with the site,
// replaced or kept by UpdateSite, refused naming the field without touching what is stored, a v5
// file (before the layout) upgraded, hand-edited JSON read as none, and SiteRfFromFields.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/store/schema.h"
#include "daemon/store/site_layout.h"
#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"
#include "tests/support/sqlite_util.h"

namespace uwb {
namespace {

using testing_util::MustOpen;
using testing_util::TempDir;

// The room of daemon/scheduling/site_rf_test.cpp: a wall at x = 5 and a rack at x 10..14.
std::vector<SiteWall> Walls() { return {SiteWall{{5, 0}, {5, 10}, 3.0, 6.0}, SiteWall{{0, 12}, {20, 12.25}, 2.5, 0}}; }
std::vector<SiteObstacle> Obstacles() {
  return {SiteObstacle{{{10, 2}, {14, 2}, {14, 4}, {10, 4}}, 0.0, 4.0, 10.0, "rack A"}};
}

SiteFields Room(const std::string& name) {
  SiteFields f;
  f.name = name;
  f.scale_px_per_m = 50;
  f.walls = Walls();
  f.obstacles = Obstacles();
  return f;
}

void ExpectSameLayout(const SiteFields& a, const std::vector<SiteWall>& walls,
                      const std::vector<SiteObstacle>& obstacles) {
  ASSERT_EQ(a.walls.size(), walls.size());
  for (size_t i = 0; i < walls.size(); ++i) {
    EXPECT_EQ(a.walls[i].from, walls[i].from) << i;
    EXPECT_EQ(a.walls[i].to, walls[i].to) << i;
    EXPECT_EQ(a.walls[i].height_m, walls[i].height_m) << i;
    EXPECT_EQ(a.walls[i].attenuation_db, walls[i].attenuation_db) << i;
  }
  ASSERT_EQ(a.obstacles.size(), obstacles.size());
  for (size_t i = 0; i < obstacles.size(); ++i) {
    EXPECT_EQ(a.obstacles[i].footprint, obstacles[i].footprint) << i;
    EXPECT_EQ(a.obstacles[i].z_min_m, obstacles[i].z_min_m) << i;
    EXPECT_EQ(a.obstacles[i].z_max_m, obstacles[i].z_max_m) << i;
    EXPECT_EQ(a.obstacles[i].attenuation_db, obstacles[i].attenuation_db) << i;
    EXPECT_EQ(a.obstacles[i].name, obstacles[i].name) << i;
  }
}

TEST(StoreSiteLayout, StoredWithTheSiteAndReadBackAfterReopen) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  std::vector<SiteWall> walls = Walls();
  walls[0].from = Vector2(5.123456789012345, 0.1 + 0.2);  // full double precision survives
  int64_t id = 0;
  {
    auto store = MustOpen(path);
    SiteFields f = Room("hall");
    f.walls = walls;
    auto site = store->CreateSite(f);
    ASSERT_TRUE(site.ok()) << site.status().ToString();
    id = site->id;
    ExpectSameLayout(site->fields, walls, Obstacles());
    auto plain = store->CreateSite(SiteFields{"yard", 50, 0, 0, 0, {}, {}, {}});
    ASSERT_TRUE(plain.ok());
    EXPECT_TRUE(plain->fields.walls.empty());
    EXPECT_TRUE(plain->fields.obstacles.empty());
  }
  auto store = MustOpen(path);
  auto site = store->GetSite(id);
  ASSERT_TRUE(site.ok());
  ExpectSameLayout(site->fields, walls, Obstacles());
  auto list = store->ListSites();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].fields.walls.size(), 2u);
  EXPECT_TRUE((*list)[1].fields.obstacles.empty());
}

TEST(StoreSiteLayout, UpdateReplacesOnlyWhatItIsAskedTo) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  const int64_t id = store->CreateSite(Room("hall"))->id;

  SiteFields renamed = Room("hall 2");
  renamed.walls.clear();
  renamed.obstacles.clear();
  auto kept = store->UpdateSite(id, renamed, BoundsUpdate::kKeep);  // LayoutUpdate{}: keep both
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->fields.name, "hall 2");
  ExpectSameLayout(kept->fields, Walls(), Obstacles());

  renamed.walls = {SiteWall{{0, 0}, {1, 0}, 2.0, 3.0}};
  ASSERT_TRUE(store->UpdateSite(id, renamed, BoundsUpdate::kKeep, LayoutUpdate{true, false}).ok());
  ExpectSameLayout(store->GetSite(id)->fields, renamed.walls, Obstacles());

  ASSERT_TRUE(store->UpdateSite(id, renamed, BoundsUpdate::kKeep, LayoutUpdate{false, true}).ok());
  ExpectSameLayout(store->GetSite(id)->fields, renamed.walls, {});

  renamed.walls.clear();
  ASSERT_TRUE(store->UpdateSite(id, renamed, BoundsUpdate::kKeep, LayoutUpdate{true, true}).ok());
  ExpectSameLayout(store->GetSite(id)->fields, {}, {});
}

TEST(StoreSiteLayout, BadLayoutIsRefusedNamingTheFieldAndNothingStoredIsLost) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  const int64_t id = store->CreateSite(Room("hall"))->id;

  struct Case {
    const char* name;
    std::vector<SiteWall> walls;
    std::vector<SiteObstacle> obstacles;
    const char* message;
  };
  std::vector<SiteWall> many(kMaxSiteWalls + 1, SiteWall{{0, 0}, {1, 0}, 3, 6});
  std::vector<SiteObstacle> many_o(kMaxSiteObstacles + 1, Obstacles()[0]);
  const SiteObstacle rack = Obstacles()[0];
  SiteObstacle two = rack;
  two.footprint.resize(2);
  SiteObstacle seventeen = rack;
  seventeen.footprint.assign(17, Vector2(1, 1));
  SiteObstacle upside = rack;
  upside.z_min_m = 5;
  SiteObstacle nan = rack;
  nan.footprint[2] = Vector2(std::nan(""), 1);
  SiteObstacle named = rack;
  named.name = std::string(65, 'x');
  SiteObstacle negative = rack;
  negative.attenuation_db = -1;
  const Case cases[] = {
      {"zero length", {Walls()[0], SiteWall{{1, 1}, {1, 1}, 3, 6}}, {}, "site.walls[1]: zero length"},
      {"flat wall", {SiteWall{{0, 0}, {1, 0}, 0, 6}}, {}, "site.walls[0]: height_m must be > 0"},
      {"wall attenuation", {SiteWall{{0, 0}, {1, 0}, 3, -2}}, {}, "site.walls[0]: attenuation_db must be >= 0"},
      {"wall far", {SiteWall{{0, 0}, {1, 2e4}, 3, 6}}, {}, "site.walls[0].to.y_m: beyond 10 km"},
      {"wall inf", {SiteWall{{0, 0}, {1, 0}, 3, INFINITY}}, {}, "site.walls[0]: a value is not finite"},
      {"too many walls", many, {}, "site.walls: 257 walls, at most 256"},
      {"too many obstacles", {}, many_o, "site.obstacles: 257 obstacles, at most 256"},
      {"two vertices", {}, {rack, two}, "site.obstacles[1]: footprint needs 3..16 vertices, got 2"},
      {"17 vertices", {}, {seventeen}, "site.obstacles[0]: footprint needs 3..16 vertices, got 17"},
      {"upside down", {}, {upside}, "site.obstacles[0]: z_min_m > z_max_m"},
      {"nan vertex", {}, {nan}, "site.obstacles[0].footprint[2].x_m: not a finite number"},
      {"long name", {}, {named}, "site.obstacles[0].name: 65 bytes, at most 64"},
      {"negative", {}, {negative}, "site.obstacles[0]: attenuation_db must be >= 0"},
  };
  for (const Case& c : cases) {
    SiteFields bad = Room("other");
    bad.walls = c.walls;
    bad.obstacles = c.obstacles;
    auto created = store->CreateSite(bad);
    ASSERT_FALSE(created.ok()) << c.name;
    EXPECT_EQ(created.status().code(), StatusCode::kInvalidArgument) << c.name;
    EXPECT_NE(std::string(created.status().message()).find(c.message), std::string::npos)
        << c.name << ": " << created.status().message();
    bad.name = "hall";
    auto updated = store->UpdateSite(id, bad, BoundsUpdate::kKeep, LayoutUpdate{true, true});
    ASSERT_FALSE(updated.ok()) << c.name;
    EXPECT_NE(std::string(updated.status().message()).find(c.message), std::string::npos) << c.name;
  }
  ExpectSameLayout(store->GetSite(id)->fields, Walls(), Obstacles());
  EXPECT_EQ(store->GetSite(id)->fields.name, "hall");
  EXPECT_EQ(store->ListSites()->size(), 1u);
}

// A file as release v5 (bounds, no layout) left it upgrades to v6: its sites keep everything (bounds
// included) and get no layout; a layout can then be set.
TEST(StoreSiteLayout, MigratesAVersion5FileKeepingItsSites) {
  TempDir dir;
  const std::string path = dir.File("v5.db");
  std::string sql = "BEGIN;";
  for (int v = 0; v < 5; ++v) sql += Migrations()[size_t(v)].sql;
  sql += "PRAGMA user_version=5;"
         "INSERT INTO sites(id, name, scale_px_per_m, origin_x_px, origin_y_px, rotation_rad, created_at_ms,"
         " updated_at_ms, bounds_json) VALUES(7, 'old hall', 42.5, 10, 20, 0.5, 100, 200,"
         " '{\"floor\":[[0,0],[10,0],[10,8]]}');"
         "COMMIT;";
  uwb::testing::RawSql(path, sql);
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), kSchemaVersion);
  auto site = store->GetSite(7);
  ASSERT_TRUE(site.ok()) << site.status().ToString();
  EXPECT_EQ(site->fields.name, "old hall");
  EXPECT_EQ(site->fields.bounds.vertex_count, 3u);
  EXPECT_TRUE(site->fields.walls.empty());
  EXPECT_TRUE(site->fields.obstacles.empty());
  SiteFields f = site->fields;
  f.walls = Walls();
  f.obstacles = Obstacles();
  ASSERT_TRUE(store->UpdateSite(7, f, BoundsUpdate::kKeep, LayoutUpdate{true, true}).ok());
  ExpectSameLayout(store->GetSite(7)->fields, Walls(), Obstacles());
  EXPECT_EQ(store->GetSite(7)->fields.bounds.vertex_count, 3u);
}

// JSON edited by hand into something that is not a valid layout reads as none, each list on its own
// (bad walls do not drop good obstacles); JSON that is not JSON at all is refused by the column.
TEST(StoreSiteLayout, InvalidStoredLayoutReadsAsNone) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  int64_t id = 0;
  {
    auto store = MustOpen(path);
    id = store->CreateSite(Room("hall"))->id;
  }
  uwb::testing::RawSql(path, "UPDATE sites SET walls_json = '[{\"from\":[1,1],\"to\":[1,1],\"height_m\":3,"
                             "\"attenuation_db\":6}]' WHERE id = " + std::to_string(id));
  {
    auto store = MustOpen(path);
    ExpectSameLayout(store->GetSite(id)->fields, {}, Obstacles());
  }
  uwb::testing::RawSql(path, "UPDATE sites SET obstacles_json = '[{\"footprint\":\"x\"}]' WHERE id = " +
                                 std::to_string(id));
  auto store = MustOpen(path);
  ExpectSameLayout(store->GetSite(id)->fields, {}, {});
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, "UPDATE sites SET walls_json = 'not json'", nullptr, nullptr, nullptr), SQLITE_CONSTRAINT);
  sqlite3_close(db);
}

TEST(StoreSiteLayout, SiteRfFromFieldsIsThePlannersView) {
  auto rf = SiteRfFromFields(Room("hall"));
  ASSERT_TRUE(rf.ok()) << rf.status().ToString();
  EXPECT_EQ(rf->walls().size(), 2u);
  EXPECT_EQ(rf->Blockers({1, 3, 1}, {16, 3, 1}), 2);  // the wall at x = 5 and the rack
  EXPECT_DOUBLE_EQ(rf->AttenuationDb({1, 3, 1}, {16, 3, 1}), 16.0);
  SiteFields bad = Room("hall");
  bad.walls[1].height_m = -1;
  auto refused = SiteRfFromFields(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(std::string(refused.status().message()).find("site.walls[1]: height_m must be > 0"), std::string::npos);
}

// The dashboard's LOS test (web/src/math/los.ts) and the gateway's (SiteRf) on the same cases
// (web/src/math/los-cases.json, also run by web/src/math/los.test.ts): they must agree.
TEST(StoreSiteLayout, SharedLineOfSightCasesAgreeWithTheDashboard) {
  std::ifstream in(std::string(UWB_SOURCE_DIR) + "/web/src/math/los-cases.json");
  ASSERT_TRUE(in) << "web/src/math/los-cases.json";
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto xy = [](const nlohmann::json& p) { return Vector2(p.value("x_m", 0.0), p.value("y_m", 0.0)); };
  SiteFields f;
  for (const auto& w : j["layout"]["walls"]) {
    SiteWall s;
    s.from = xy(w["from"]);
    s.to = xy(w["to"]);
    s.height_m = w.value("height_m", s.height_m);
    s.attenuation_db = w.value("attenuation_db", s.attenuation_db);
    f.walls.push_back(s);
  }
  for (const auto& o : j["layout"]["obstacles"]) {
    SiteObstacle s;
    for (const auto& v : o["footprint"]) s.footprint.push_back(xy(v));
    s.z_min_m = o.value("z_min_m", s.z_min_m);
    s.z_max_m = o.value("z_max_m", s.z_max_m);
    s.attenuation_db = o.value("attenuation_db", s.attenuation_db);
    s.name = o.value("name", "");
    f.obstacles.push_back(s);
  }
  auto rf = SiteRfFromFields(f);
  ASSERT_TRUE(rf.ok()) << rf.status().ToString();
  ASSERT_GE(j["cases"].size(), 10u);
  for (const auto& c : j["cases"]) {
    const Eigen::Vector3d p(c["p"][0].get<double>(), c["p"][1].get<double>(), c["p"][2].get<double>());
    const Eigen::Vector3d q(c["q"][0].get<double>(), c["q"][1].get<double>(), c["q"][2].get<double>());
    EXPECT_EQ(rf->Blockers(p, q), c["blockers"].get<int>()) << c["why"].get<std::string>();
    EXPECT_EQ(rf->Blockers(q, p), c["blockers"].get<int>()) << c["why"].get<std::string>() << " (reversed)";
  }
}

}  // namespace
}  // namespace uwb
