#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>

#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::MustOpen;
using testing_util::TempDir;

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kT0 = 1'700'000'000'000 * kMs;

PositionRecord Sample(uint64_t tag, int64_t t_ns, PositionSource source = PositionSource::kServer) {
  PositionRecord p;
  p.tag_id = tag;
  p.t_ns = t_ns;
  p.source = source;
  p.x_m = static_cast<double>(t_ns - kT0) / 1e9;
  p.y_m = 2;
  p.z_m = 1;
  p.cov_m2 = {0.01, 0.001, 0, 0.02, 0, 0.05};
  p.quality = 0.9;
  return p;
}

// Rows on disk, read through a separate connection (what a crash would leave).
int64_t RowsOnDisk(const std::string& path) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, "SELECT count(*) FROM position_history", -1, &st, nullptr),
            SQLITE_OK);
  EXPECT_EQ(sqlite3_step(st), SQLITE_ROW);
  const int64_t n = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

TEST(StorePositions, BatchedBySizeAndByFlush) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  StoreOptions o;
  o.position_batch_size = 10;
  auto store = MustOpen(path, o);
  ASSERT_TRUE(store);
  for (int i = 0; i < 9; ++i) {
    PositionRecord p = Sample(1, kT0 + i * kMs);
    ASSERT_TRUE(store->AppendPositions({&p, 1}).ok());
  }
  EXPECT_EQ(store->buffered_positions(), 9u);
  EXPECT_EQ(RowsOnDisk(path), 0);
  PositionRecord tenth = Sample(1, kT0 + 9 * kMs);
  ASSERT_TRUE(store->AppendPositions({&tenth, 1}).ok());
  EXPECT_EQ(store->buffered_positions(), 0u);
  EXPECT_EQ(RowsOnDisk(path), 10);
  PositionRecord more[3] = {Sample(1, kT0 + 20 * kMs), Sample(2, kT0), Sample(2, kT0 + kMs)};
  ASSERT_TRUE(store->AppendPositions(more).ok());
  EXPECT_EQ(RowsOnDisk(path), 10);
  ASSERT_TRUE(store->FlushPositions().ok());
  EXPECT_EQ(RowsOnDisk(path), 13);

  PositionRecord bad = Sample(3, kT0);
  bad.cov_m2[4] = std::nan("");
  auto rejected = store->AppendPositions({&bad, 1});
  EXPECT_EQ(rejected.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(rejected.message()).find("cov_yz"), std::string::npos) << rejected.message();
  EXPECT_EQ(store->buffered_positions(), 0u);
}

TEST(StorePositions, QueryByTimeRangeLimitAndSourceAndLatest) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  std::vector<PositionRecord> batch;
  for (int i = 0; i < 100; ++i) {
    batch.push_back(Sample(7, kT0 + i * 100 * kMs));
    batch.push_back(Sample(7, kT0 + i * 100 * kMs, PositionSource::kTag));
    batch.push_back(Sample(8, kT0 + i * 100 * kMs));
  }
  ASSERT_TRUE(store->AppendPositions(batch).ok());
  // Unflushed samples are visible to queries (they flush first).
  auto range = store->QueryPositions(7, kT0 + 1000 * kMs, kT0 + 2000 * kMs, 1000);
  ASSERT_TRUE(range.ok()) << range.status().ToString();
  ASSERT_EQ(range->size(), 20u);  // 10 instants x 2 sources, end exclusive
  EXPECT_EQ(range->front().t_ns, kT0 + 1000 * kMs);
  EXPECT_EQ(range->back().t_ns, kT0 + 1900 * kMs);
  for (size_t i = 1; i < range->size(); ++i) EXPECT_LE((*range)[i - 1].t_ns, (*range)[i].t_ns);
  EXPECT_DOUBLE_EQ(range->front().x_m, 1.0);
  EXPECT_DOUBLE_EQ(range->front().cov_m2[3], 0.02);
  EXPECT_DOUBLE_EQ(range->front().quality, 0.9);

  auto tag_only = store->QueryPositions(7, kT0, kT0 + 1000 * kMs, 1000, PositionSource::kTag);
  ASSERT_TRUE(tag_only.ok());
  EXPECT_EQ(tag_only->size(), 10u);
  for (const auto& p : *tag_only) EXPECT_EQ(p.source, PositionSource::kTag);
  EXPECT_EQ(store->QueryPositions(7, kT0, kT0 + 100000 * kMs, 5)->size(), 5u);
  EXPECT_TRUE(store->QueryPositions(9, kT0, kT0 + 100000 * kMs, 5)->empty());

  // An older sample appended later does not replace the latest.
  PositionRecord old = Sample(8, kT0 - 5000 * kMs);
  ASSERT_TRUE(store->AppendPositions({&old, 1}).ok());
  auto latest = store->LatestPositions();
  ASSERT_TRUE(latest.ok());
  ASSERT_EQ(latest->size(), 3u);  // (7, server), (7, tag), (8, server)
  for (const auto& p : *latest) EXPECT_EQ(p.t_ns, kT0 + 99 * 100 * kMs);
}

TEST(StorePositions, RetentionAndDownsampling) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  constexpr int64_t kDay = 86'400'000 * kMs;
  const int64_t now = kT0 + 10 * kDay;
  std::vector<PositionRecord> batch;
  // Tag 1: a sample every 100 ms over the first 10 s of days 0 (old) and 9 (recent).
  for (int day : {0, 9}) {
    for (int i = 0; i < 100; ++i) {
      batch.push_back(Sample(1, kT0 + day * kDay + i * 100 * kMs));
      batch.push_back(Sample(1, kT0 + day * kDay + i * 100 * kMs, PositionSource::kTag));
    }
  }
  ASSERT_TRUE(store->AppendPositions(batch).ok());

  // Downsample everything older than 1 day to one sample per tag and source per second.
  HistoryPolicy down;
  down.downsample_interval_ms = 1000;
  down.downsample_older_than_ms = 86'400'000;
  auto r1 = store->PruneHistory(down, now);
  ASSERT_TRUE(r1.ok()) << r1.status().ToString();
  EXPECT_EQ(r1->deleted_by_downsampling, 2 * 90);
  auto old_day = store->QueryPositions(1, kT0, kT0 + kDay, 100000);
  ASSERT_TRUE(old_day.ok());
  ASSERT_EQ(old_day->size(), 20u);  // 10 s x 2 sources
  for (const auto& p : *old_day) EXPECT_EQ((p.t_ns - kT0) % (1000 * kMs), 0) << p.t_ns;
  EXPECT_EQ(store->QueryPositions(1, kT0 + 9 * kDay, now, 100000)->size(), 200u);  // untouched
  // Idempotent.
  EXPECT_EQ(store->PruneHistory(down, now)->deleted_by_downsampling, 0);

  // Retention of 5 days drops day 0 entirely and keeps the latest positions.
  HistoryPolicy keep;
  keep.retention_days = 5;
  auto r2 = store->PruneHistory(keep, now);
  ASSERT_TRUE(r2.ok());
  EXPECT_EQ(r2->deleted_by_retention, 20);
  EXPECT_TRUE(store->QueryPositions(1, kT0, kT0 + kDay, 100000)->empty());
  EXPECT_EQ(store->QueryPositions(1, kT0, now, 100000)->size(), 200u);
  EXPECT_EQ(store->LatestPositions()->size(), 2u);

  HistoryPolicy invalid;
  invalid.downsample_interval_ms = 0;
  EXPECT_EQ(store->PruneHistory(invalid, now).status().code(), StatusCode::kInvalidArgument);
}

TEST(StorePositions, ReopenKeepsFlushedHistory) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    std::vector<PositionRecord> batch = {Sample(1, kT0), Sample(1, kT0 + kMs)};
    ASSERT_TRUE(store->AppendPositions(batch).ok());
  }  // the destructor flushes
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->QueryPositions(1, kT0, kT0 + 10 * kMs, 10)->size(), 2u);
}

}  // namespace
}  // namespace uwb
