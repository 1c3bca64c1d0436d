// Crash and corruption behaviour on real files: kill -9 during a burst of survey edits, corrupt
// files, and the single-writer lock.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::MakeAnchor;
using testing_util::MustOpen;
using testing_util::TempDir;

constexpr int kAnchors = 4;
constexpr size_t kBatch = 8;

bool WriteAll(int fd, const void* data, size_t n) {
  const auto* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w <= 0) return false;
    p += w;
    n -= static_cast<size_t>(w);
  }
  return true;
}

// Edit i writes x_m = XOf(i): distinct per edit, growing, and within the 10 km anchor limit.
double XOf(int64_t i) { return static_cast<double>(i) / 1000.0; }

// The child: edits until killed. Message +i: edit i returned OK; -i: every sample up to i flushed.
[[noreturn]] void EditForever(const std::string& path, int fd, int64_t first) {
  StoreOptions o;
  o.position_batch_size = kBatch;
  auto opened = Store::Open(path, o);
  if (!opened.ok()) ::_exit(2);
  Store& store = **opened;
  for (int64_t i = first;; ++i) {
    bool ok;
    if (i % 10 == 0) {
      ok = store.AddAnchor(MakeAnchor("E" + std::to_string(i), XOf(i), 0, 0), "kid")
               .ok();
    } else {
      AnchorPatch p;
      p.x_m = XOf(i);
      ok = store.UpdateAnchor("A" + std::to_string(i % kAnchors), p, "kid").ok();
    }
    if (!ok || !WriteAll(fd, &i, sizeof i)) ::_exit(3);
    PositionRecord s;
    s.tag_id = 1;
    s.t_ns = i;
    if (!store.AppendPositions({&s, 1}).ok()) ::_exit(4);
    if (store.buffered_positions() == 0) {
      const int64_t flushed = -i;
      if (!WriteAll(fd, &flushed, sizeof flushed)) ::_exit(3);
    }
  }
}

TEST(StoreDurability, KillNineLosesNoAcknowledgedSurveyEdit) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    for (int a = 0; a < kAnchors; ++a) {
      ASSERT_TRUE(store->AddAnchor(MakeAnchor("A" + std::to_string(a), 0, 0, 0), "setup").ok());
    }
  }
  const unsigned seed = std::random_device{}();
  std::mt19937 rng(seed);
  SCOPED_TRACE("seed " + std::to_string(seed));
  const auto started = std::chrono::steady_clock::now();
  size_t total_acked = 0;
  for (int round = 0; round < 5; ++round) {
    const int64_t first = (round + 1) * 1'000'000 + 1;
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      EditForever(path, fds[1], first);
    }
    ::close(fds[1]);
    int64_t msg = 0;
    ASSERT_EQ(::read(fds[0], &msg, sizeof msg), static_cast<ssize_t>(sizeof msg));  // running
    std::this_thread::sleep_for(std::chrono::microseconds(
        std::uniform_int_distribution<int>(0, 400'000)(rng)));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited by itself with " << WEXITSTATUS(status);

    std::vector<int64_t> acked = {msg};
    int64_t flushed_up_to = 0;
    while (::read(fds[0], &msg, sizeof msg) == static_cast<ssize_t>(sizeof msg)) {
      if (msg > 0) acked.push_back(msg); else flushed_up_to = -msg;
    }
    ::close(fds[0]);
    total_acked += acked.size();

    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    std::map<std::string, std::set<double>> history_x;  // every x_m ever written per anchor
    for (int a = 0; a < kAnchors; ++a) {
      const std::string id = "A" + std::to_string(a);
      for (const auto& e : *store->AnchorHistory(id)) {
        const auto changes = nlohmann::json::parse(e.changes_json);
        if (changes.contains("x_m")) history_x[id].insert(changes["x_m"]["new"].get<double>());
      }
    }
    for (int64_t i : acked) {
      if (i % 10 == 0) {
        auto e = store->GetAnchor("E" + std::to_string(i));
        ASSERT_TRUE(e.ok()) << "acknowledged add of E" << i << " lost (round " << round << ")";
        EXPECT_DOUBLE_EQ(e->fields.x_m, XOf(i));
      } else {
        const std::string id = "A" + std::to_string(i % kAnchors);
        ASSERT_TRUE(history_x[id].count(XOf(i)))
            << "acknowledged edit " << i << " of " << id << " lost (round " << round << ")";
        EXPECT_GE(store->GetAnchor(id)->fields.x_m, XOf(i));  // x only grows
      }
    }
    // Positions: every flushed sample is there; at most the last batch is missing.
    auto samples = store->QueryPositions(1, first, first + 10'000'000, 10'000'000);
    ASSERT_TRUE(samples.ok());
    if (flushed_up_to > 0) {
      EXPECT_GE(static_cast<int64_t>(samples->size()), flushed_up_to - first + 1);
    }
    const int64_t last_acked = acked.back();
    EXPECT_GE(static_cast<int64_t>(samples->size()) + static_cast<int64_t>(kBatch),
              last_acked - first + 1);
    std::cout << "round " << round << ": " << acked.size() << " acknowledged edits, "
              << samples->size() << " samples kept, all present\n";
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::cout << total_acked << " acknowledged FULL-sync edits in " << s << " s (incl. checks)\n";
}

std::string Bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

TEST(StoreDurability, GarbageFileGivesDataLossAndIsNotOverwritten) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  std::mt19937 rng(7);
  std::string garbage(8192, '\0');
  for (char& c : garbage) c = static_cast<char>(rng());
  WriteBytes(path, garbage);
  auto r = Store::Open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().ToString();
  EXPECT_NE(std::string(r.status().message()).find(path), std::string::npos);
  EXPECT_NE(std::string(r.status().message()).find("not modified"), std::string::npos);
  EXPECT_EQ(Bytes(path), garbage);
}

TEST(StoreDurability, CorruptSchemaPageGivesDataLossAndIsNotOverwritten) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->AddAnchor(MakeAnchor("A1", 1, 2, 3), "t").ok());
  }
  std::string bytes = Bytes(path);
  ASSERT_GT(bytes.size(), 4096u);
  for (size_t i = 100; i < 4096; ++i) bytes[i] = static_cast<char>(0xA5);
  WriteBytes(path, bytes);
  auto r = Store::Open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().ToString();
  EXPECT_EQ(Bytes(path), bytes);
}

// A store with enough position history to span many pages, none of them free.
int64_t MakeManyPagesStore(const std::string& path) {
  auto store = MustOpen(path);
  if (!store) return 0;
  EXPECT_TRUE(store->AddAnchor(MakeAnchor("A1", 1, 2, 3), "t").ok());
  std::vector<PositionRecord> batch(200);
  for (int64_t round = 0; round < 20; ++round) {
    for (size_t i = 0; i < batch.size(); ++i) {
      batch[i].tag_id = 1 + i % 4;
      batch[i].t_ns = round * 1000 + static_cast<int64_t>(i);
      batch[i].x_m = static_cast<double>(i);
    }
    EXPECT_TRUE(store->AppendPositions(batch).ok());
    EXPECT_TRUE(store->FlushPositions().ok());
  }
  store.reset();  // the last close checkpoints the WAL into the main file and removes it
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  auto query = [db](const char* sql) {
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql, -1, &st, nullptr), SQLITE_OK);
    EXPECT_EQ(sqlite3_step(st), SQLITE_ROW);
    const int64_t v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    return v;
  };
  EXPECT_EQ(query("PRAGMA freelist_count"), 0);  // every page is in use
  const int64_t pages = query("PRAGMA page_count");
  EXPECT_EQ(query("PRAGMA page_size"), 4096);
  sqlite3_close(db);
  return pages;
}

// Overwrites page `page` (1-based) of the file with 0xA5.
void CorruptPage(const std::string& path, int64_t page) {
  std::string bytes = Bytes(path);
  const size_t off = static_cast<size_t>(page - 1) * 4096;
  ASSERT_LE(off + 4096, bytes.size());
  for (size_t i = off; i < off + 4096; ++i) bytes[i] = static_cast<char>(0xA5);
  WriteBytes(path, bytes);
}

bool Exists(const std::string& path) { return ::access(path.c_str(), F_OK) == 0; }

TEST(StoreDurability, CorruptPageInTheMiddleIsRefusedBeforeAnyWrite) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  const int64_t pages = MakeManyPagesStore(path);
  ASSERT_GT(pages, 20);
  CorruptPage(path, pages / 2);
  const std::string before = Bytes(path);
  auto r = Store::Open(path);
  ASSERT_FALSE(r.ok()) << "a corrupt database was opened";
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().ToString();
  EXPECT_NE(std::string(r.status().message()).find("database " + path + " is corrupt"), std::string::npos)
      << r.status().message();
  EXPECT_NE(std::string(r.status().message()).find("not modified"), std::string::npos);
  EXPECT_EQ(Bytes(path), before);
  EXPECT_FALSE(Exists(path + "-wal"));
  EXPECT_FALSE(Exists(path + "-shm"));
  // Refused again on the next start, the same way.
  EXPECT_EQ(Store::Open(path).status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(Bytes(path), before);
}

// A WAL left by a crash is not checkpointed into a corrupt main file either.
TEST(StoreDurability, CorruptPageWithALeftoverWalLeavesBothFilesAsTheyWere) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  const int64_t pages = MakeManyPagesStore(path);
  ASSERT_GT(pages, 20);
  {
    // A writer that dies without checkpointing: its committed frames stay in the WAL.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    sqlite3_db_config(db, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
    ASSERT_EQ(sqlite3_exec(db, "PRAGMA wal_autocheckpoint=0;"
                               "INSERT INTO settings(key, value_json, updated_at_ms, who)"
                               " VALUES('crash', '1', 1, 't');", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  ASSERT_TRUE(Exists(path + "-wal"));
  CorruptPage(path, pages / 2);
  const std::string main_before = Bytes(path);
  const std::string wal_before = Bytes(path + "-wal");
  ASSERT_GT(wal_before.size(), 0u);
  auto r = Store::Open(path);
  ASSERT_FALSE(r.ok()) << "a corrupt database was opened";
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().ToString();
  EXPECT_EQ(Bytes(path), main_before);
  EXPECT_EQ(Bytes(path + "-wal"), wal_before);
}

TEST(StoreDurability, SchemaThatIsNotItsVersionsIsRefusedAndNotModified) {
  struct Case {
    const char* sql;
    const char* expected;
  } cases[] = {
      {"DROP TABLE position_latest", "table position_latest is missing"},
      {"ALTER TABLE devices DROP COLUMN hardware_revision", "table devices has no column hardware_revision"},
      {"CREATE TABLE extra(x)", "unexpected table extra"},
  };
  for (const Case& c : cases) {
    TempDir dir;
    const std::string path = dir.File("s.db");
    { ASSERT_TRUE(MustOpen(path)); }
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, c.sql, nullptr, nullptr, nullptr), SQLITE_OK) << c.sql;
    sqlite3_close(db);
    const std::string before = Bytes(path);
    auto r = Store::Open(path);
    ASSERT_FALSE(r.ok()) << c.sql;
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().ToString();
    EXPECT_NE(std::string(r.status().message()).find("does not have the schema of version"), std::string::npos)
        << r.status().message();
    EXPECT_NE(std::string(r.status().message()).find(c.expected), std::string::npos) << r.status().message();
    EXPECT_EQ(Bytes(path), before) << c.sql;
    EXPECT_FALSE(Exists(path + "-wal"));
  }
}

TEST(StoreDurability, SecondWriterIsRefused) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  auto first = MustOpen(path);
  ASSERT_TRUE(first);
  auto second = Store::Open(path);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(std::string(second.status().message()).find("in use"), std::string::npos);
  first.reset();
  EXPECT_TRUE(Store::Open(path).ok());
}

}  // namespace
}  // namespace uwb
