#include <gtest/gtest.h>

#include "tests/support/sqlite_util.h"
#include <sqlite3.h>

#include <fstream>
#include <iterator>

#include "daemon/store/schema.h"
#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::MustOpen;
using testing_util::TempDir;

TEST(StoreSchema, MigrationListIsConsistent) {
  // 1..kSchemaVersion, each once, in order.
  ASSERT_FALSE(Migrations().empty());
  EXPECT_EQ(Migrations().front().version, 1);
  EXPECT_EQ(Migrations().back().version, kSchemaVersion);
  for (size_t i = 1; i < Migrations().size(); ++i) {
    EXPECT_EQ(Migrations()[i].version, Migrations()[i - 1].version + 1);
  }
}

TEST(StoreSchema, FreshDatabaseIsCurrentAndInWalMode) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), kSchemaVersion);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
  sqlite3_finalize(st);
  sqlite3_close(db);
}

TEST(StoreSchema, MigratesVersion1ToCurrentKeepingData) {
  TempDir dir;
  const std::string path = dir.File("v1.db");
  // A database exactly as the first release left it.
  uwb::testing::RawSql(path, std::string("BEGIN;") + Migrations()[0].sql +
                    "PRAGMA user_version=1;"
                    "INSERT INTO anchors(id, x_m, y_m, z_m, antenna_delay_ticks, created_at_ms,"
                    " updated_at_ms) VALUES('A1', 1.5, 2.5, 3.0, 16400, 10, 10);"
                    "INSERT INTO devices(device_id, role, public_key, state, created_at_ms)"
                    " VALUES(42, 'tag', zeroblob(32), 'approved', 10);"
                    "INSERT INTO config_revisions(created_at_ms, who, config, summary_json, reason)"
                    " VALUES(10, 'op', x'0102', '{}', 'initial');"
                    "COMMIT;");
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), kSchemaVersion);
  auto a = store->GetAnchor("A1");
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_DOUBLE_EQ(a->fields.y_m, 2.5);
  EXPECT_EQ(a->fields.antenna_delay_ticks, 16400);
  auto d = store->GetDevice(42);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->state, DeviceState::kApproved);
  EXPECT_EQ(d->hardware_revision, "");  // column added by v2
  EXPECT_FALSE(d->last_config_result.has_value());
  EXPECT_EQ(store->LatestConfigRevision()->revision, 1);
  // v3 tables work.
  PositionRecord p;
  p.tag_id = 42;
  p.t_ns = 5;
  ASSERT_TRUE(store->AppendPositions({&p, 1}).ok());
  EXPECT_EQ(store->QueryPositions(42, 0, 10, 10)->size(), 1u);
}

TEST(StoreSchema, NewerDatabaseIsRefusedAndLeftAlone) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  { ASSERT_TRUE(MustOpen(path)); }
  uwb::testing::RawSql(path, "PRAGMA user_version=99");
  const std::string before = uwb::testing::FileBytes(path);
  auto r = Store::Open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(r.status().message()).find("schema version 99"), std::string::npos)
      << r.status().message();
  EXPECT_EQ(uwb::testing::FileBytes(path), before);
}

TEST(StoreSchema, ForeignSqliteFileIsRefused) {
  TempDir dir;
  const std::string path = dir.File("other.db");
  uwb::testing::RawSql(path, "CREATE TABLE notes(x); INSERT INTO notes VALUES(1);");
  const std::string before = uwb::testing::FileBytes(path);
  auto r = Store::Open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(r.status().message()).find("not a uwbd store"), std::string::npos);
  EXPECT_EQ(uwb::testing::FileBytes(path), before);
}

TEST(StoreSchema, MissingFileWithoutCreateIsNotFound) {
  TempDir dir;
  StoreOptions o;
  o.create_if_missing = false;
  auto r = Store::Open(dir.File("absent.db"), o);
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace uwb
