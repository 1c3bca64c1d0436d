// Store: tag calibrations (migration 12): round trip, replace, bad input, the bound, ordering, a v11
// database.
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

TagCalibrationRecord MakeTag(uint32_t id, int64_t started_ms, const std::string& state = "collecting") {
  TagCalibrationRecord r;
  r.calibration_id = id;
  r.device_id = 0xdeca000000000001ull;
  r.who = "op";
  r.x_m = 3;
  r.y_m = 4;
  r.z_m = 1;
  r.duration_s = 10;
  r.started_at_ms = started_ms;
  r.state = state;
  r.current_delay_ticks = 16385;
  r.result_json = R"({"anchors":[]})";
  return r;
}

TEST(StoreTagCalibrations, RoundTripReplaceAndReopen) {
  TempDir dir;
  FakeClock clock;
  auto store = MustOpen(dir.File("s.db"), clock.Options());
  ASSERT_TRUE(store);
  TagCalibrationRecord r = MakeTag(9, 1000);
  ASSERT_TRUE(store->SaveTagCalibration(r).ok());
  auto got = store->GetTagCalibration(9);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->device_id, 0xdeca000000000001ull);
  EXPECT_EQ(got->state, "collecting");
  EXPECT_DOUBLE_EQ(got->y_m, 4);
  EXPECT_FALSE(got->finished_at_ms.has_value());
  EXPECT_FALSE(got->accepted);
  EXPECT_EQ(got->updated_at_ms, clock.now->load());

  clock.Advance(500);
  r.state = "done";
  r.finished_at_ms = 11000;
  r.message = "delay error +12.00 ticks";
  r.result_json = R"({"result":{"proposed_register_ticks":16391}})";
  r.accepted = true;
  r.settings_sequence = 3;
  ASSERT_TRUE(store->SaveTagCalibration(r).ok());
  store.reset();
  store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  got = store->GetTagCalibration(9);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->state, "done");
  EXPECT_EQ(got->finished_at_ms, 11000);
  EXPECT_EQ(got->message, r.message);
  EXPECT_EQ(got->result_json, r.result_json);
  EXPECT_TRUE(got->accepted);
  EXPECT_EQ(got->settings_sequence, 3u);
  EXPECT_EQ(store->ListTagCalibrations()->size(), 1u);
  auto missing = store->GetTagCalibration(10);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(missing.status().message()).find("tag calibration 10"), std::string::npos);
}

TEST(StoreTagCalibrations, BadInputIsRefusedNamingTheField) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  auto refused = [&](TagCalibrationRecord r, const char* word) {
    const Status st = store->SaveTagCalibration(r);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << word;
    EXPECT_NE(std::string(st.message()).find(word), std::string::npos) << st.message();
  };
  refused(MakeTag(0, 1), "calibration_id");
  TagCalibrationRecord r = MakeTag(1, 1);
  r.device_id = 0;
  refused(r, "device_id");
  refused(MakeTag(1, 1, "solving"), "solving");
  r = MakeTag(1, 1);
  r.duration_s = 0;
  refused(r, "duration_s");
  r = MakeTag(1, 1);
  r.result_json = "{nope";
  refused(r, "result_json");
  EXPECT_TRUE(store->ListTagCalibrations()->empty());
}

TEST(StoreTagCalibrations, NewestFirstAndBounded) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  const size_t n = Store::kMaxTagCalibrations + 5;
  for (size_t i = 1; i <= n; ++i) ASSERT_TRUE(store->SaveTagCalibration(MakeTag(uint32_t(500 + i), int64_t(i) * 10)).ok());
  auto all = store->ListTagCalibrations();
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), Store::kMaxTagCalibrations);
  EXPECT_EQ(all->front().calibration_id, 500 + n);
  for (size_t i = 1; i < all->size(); ++i) EXPECT_GT((*all)[i - 1].started_at_ms, (*all)[i].started_at_ms);
  EXPECT_EQ(store->GetTagCalibration(501).status().code(), StatusCode::kNotFound) << "the oldest pruned";
  EXPECT_EQ(store->ListTagCalibrations(2)->size(), 2u);
}

TEST(StoreTagCalibrations, MigratesAVersion11Database) {
  TempDir dir;
  const std::string path = dir.File("v11.db");
  std::string sql = "BEGIN;";
  for (const Migration& m : Migrations()) {
    if (m.version <= 11) sql += m.sql;
  }
  sql += "PRAGMA user_version=11;"
         "INSERT INTO calibration_runs(run_id, who, options_json, started_at_ms, state, result_json, updated_at_ms)"
         " VALUES(4, 'op', '{}', 10, 'done', '{}', 10);"
         "COMMIT;";
  uwb::testing::RawSql(path, sql);
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), 12);
  EXPECT_EQ(store->GetCalibrationRun(4)->who, "op") << "the v11 rows are kept";
  EXPECT_TRUE(store->ListTagCalibrations()->empty());
  ASSERT_TRUE(store->SaveTagCalibration(MakeTag(3, 5, "done")).ok());
  EXPECT_EQ(store->ListTagCalibrations()->size(), 1u);
}

}  // namespace
}  // namespace uwb
