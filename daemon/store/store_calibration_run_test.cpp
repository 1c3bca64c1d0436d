// Store: calibration runs (migration 11): round trip, replace, the bound, ordering, a v10 database.
#include <gtest/gtest.h>

#include <string>

#include "daemon/store/schema.h"
#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"
#include "tests/support/sqlite_util.h"

namespace uwb {
namespace {

using testing_util::FakeClock;
using testing_util::MustOpen;
using testing_util::TempDir;

CalibrationRunRecord MakeRun(uint32_t id, int64_t started_ms, const std::string& state = "pushing") {
  CalibrationRunRecord r;
  r.run_id = id;
  r.who = "op";
  r.options_json = R"({"rounds":10,"delays":true})";
  r.started_at_ms = started_ms;
  r.state = state;
  r.result_json = R"({"anchors":[]})";
  return r;
}

TEST(StoreCalibrationRuns, RoundTripAndReplace) {
  TempDir dir;
  FakeClock clock;
  auto store = MustOpen(dir.File("s.db"), clock.Options());
  ASSERT_TRUE(store);
  CalibrationRunRecord r = MakeRun(7, 1000);
  ASSERT_TRUE(store->SaveCalibrationRun(r).ok());
  auto got = store->GetCalibrationRun(7);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->who, "op");
  EXPECT_EQ(got->state, "pushing");
  EXPECT_FALSE(got->finished_at_ms.has_value());
  EXPECT_EQ(got->options_json, r.options_json);
  EXPECT_TRUE(got->accepted.empty());
  EXPECT_EQ(got->updated_at_ms, clock.now->load());

  // Finished, then accepted: the same row replaced.
  clock.Advance(500);
  r.state = "done";
  r.finished_at_ms = 1400;
  r.message = "5 anchors solved";
  r.result_json = R"({"anchors":[{"id":"A1"}]})";
  r.accepted = {"A1", "A3"};
  r.accepted_revision = 12;
  ASSERT_TRUE(store->SaveCalibrationRun(r).ok());
  got = store->GetCalibrationRun(7);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->state, "done");
  EXPECT_EQ(got->finished_at_ms, 1400);
  EXPECT_EQ(got->message, "5 anchors solved");
  EXPECT_EQ(got->result_json, r.result_json);
  EXPECT_EQ(got->accepted, (std::vector<std::string>{"A1", "A3"}));
  EXPECT_EQ(got->accepted_revision, 12);
  EXPECT_EQ(store->ListCalibrationRuns()->size(), 1u);

  // Survives a reopen.
  store.reset();
  store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  got = store->GetCalibrationRun(7);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->accepted_revision, 12);

  auto missing = store->GetCalibrationRun(8);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(missing.status().message()).find("calibration run 8"), std::string::npos);
}

TEST(StoreCalibrationRuns, BadInputIsRefusedNamingTheField) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  CalibrationRunRecord r = MakeRun(0, 1);
  EXPECT_EQ(store->SaveCalibrationRun(r).code(), StatusCode::kInvalidArgument);
  r = MakeRun(1, 1, "exploded");
  Status st = store->SaveCalibrationRun(r);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(st.message()).find("exploded"), std::string::npos);
  r = MakeRun(1, 1);
  r.result_json = "{not json";
  st = store->SaveCalibrationRun(r);
  EXPECT_NE(std::string(st.message()).find("result_json"), std::string::npos) << st.message();
  EXPECT_TRUE(store->ListCalibrationRuns()->empty());
}

TEST(StoreCalibrationRuns, NewestFirstAndBounded) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  const size_t n = Store::kMaxCalibrationRuns + 7;
  for (size_t i = 1; i <= n; ++i) ASSERT_TRUE(store->SaveCalibrationRun(MakeRun(uint32_t(1000 + i), int64_t(i) * 10)).ok());
  auto all = store->ListCalibrationRuns();
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), Store::kMaxCalibrationRuns);
  EXPECT_EQ(all->front().run_id, 1000 + n);
  EXPECT_EQ(all->back().run_id, 1000 + n - Store::kMaxCalibrationRuns + 1);
  for (size_t i = 1; i < all->size(); ++i) EXPECT_GT((*all)[i - 1].started_at_ms, (*all)[i].started_at_ms);
  // The oldest were pruned.
  EXPECT_EQ(store->GetCalibrationRun(1001).status().code(), StatusCode::kNotFound);
  auto three = store->ListCalibrationRuns(3);
  ASSERT_EQ(three->size(), 3u);
  EXPECT_EQ((*three)[2].run_id, 1000 + n - 2);
}

TEST(StoreCalibrationRuns, MigratesAVersion10Database) {
  TempDir dir;
  const std::string path = dir.File("v10.db");
  std::string sql = "BEGIN;";
  for (const Migration& m : Migrations()) {
    if (m.version <= 10) sql += m.sql;
  }
  sql += "PRAGMA user_version=10;"
         "INSERT INTO anchors(id, x_m, y_m, z_m, antenna_delay_ticks, created_at_ms, updated_at_ms)"
         " VALUES('A1', 1, 2, 3, 16400, 10, 10);"
         "COMMIT;";
  uwb::testing::RawSql(path, sql);
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), kSchemaVersion);
  EXPECT_EQ(store->GetAnchor("A1")->fields.antenna_delay_ticks, 16400);
  EXPECT_TRUE(store->ListCalibrationRuns()->empty());
  ASSERT_TRUE(store->SaveCalibrationRun(MakeRun(3, 5)).ok());
  EXPECT_EQ(store->ListCalibrationRuns()->size(), 1u);
}

}  // namespace
}  // namespace uwb
