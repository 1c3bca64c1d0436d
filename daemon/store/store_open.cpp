// Store: opening, migrating, closing, and flushing the batched writes.
#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <utility>

#include <spdlog/spdlog.h>

#include "daemon/store/schema.h"
#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"

namespace uwb {

namespace store_internal {

Status FromSqlite(const SqliteError& e, const std::string& what) {
  StatusCode code = StatusCode::kInternal;
  switch (e.code()) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      code = StatusCode::kDataLoss;
      break;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_CANTOPEN:
    case SQLITE_IOERR:
    case SQLITE_READONLY:
      code = StatusCode::kUnavailable;
      break;
    case SQLITE_FULL:
      code = StatusCode::kResourceExhausted;
      break;
    case SQLITE_CONSTRAINT:
      if (e.extended_code() == SQLITE_CONSTRAINT_UNIQUE ||
          e.extended_code() == SQLITE_CONSTRAINT_PRIMARYKEY) {
        code = StatusCode::kAlreadyExists;
      } else if (e.extended_code() == SQLITE_CONSTRAINT_FOREIGNKEY) {
        code = StatusCode::kNotFound;
      } else {
        code = StatusCode::kInvalidArgument;
      }
      break;
    default:
      break;
  }
  return {code, what + ": " + e.what()};
}

std::string DeviceIdText(uint64_t device_id) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(device_id));
  return buf;
}

}  // namespace store_internal

using store_internal::FromSqlite;
using store_internal::ToDb;

const char* HistoryActionName(HistoryAction action) {
  switch (action) {
    case HistoryAction::kCreate: return "create";
    case HistoryAction::kUpdate: return "update";
    case HistoryAction::kDelete: return "delete";
  }
  return "?";
}

const char* DeviceRoleName(DeviceRole role) { return role == DeviceRole::kTag ? "tag" : "anchor"; }

const char* DeviceStateName(DeviceState state) {
  switch (state) {
    case DeviceState::kPending: return "pending";
    case DeviceState::kApproved: return "approved";
    case DeviceState::kRejected: return "rejected";
  }
  return "?";
}

namespace {

// Takes the single-writer lock; returns the fd or -1 with `error` set.
int TakeLock(const std::string& lock_path, Status& error) {
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = {StatusCode::kUnavailable,
             "cannot create lock file " + lock_path + ": " + std::strerror(errno)};
    return -1;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd);
    error = {StatusCode::kUnavailable,
             err == EWOULDBLOCK ? "database is in use by another writer (lock file " + lock_path + ")"
                                : "cannot lock " + lock_path + ": " + std::strerror(err)};
    return -1;
  }
  return fd;
}

// The first line of PRAGMA quick_check: "ok", or the first problem found. Reads every page of the
// file (and of the WAL) and checks the b-tree structure; writes nothing.
std::string QuickCheck(Database& db) {
  Statement check(db.raw(), "PRAGMA quick_check(1)");
  return check.Step() ? check.Text(0) : "no answer";
}

// Connection setup and migration; throws SqliteError. Every check that can refuse the file runs
// first and only reads (user_version, schema objects, integrity, the schema itself); the first write
// (switching to WAL, the migrations) comes after all of them. Returns a non-OK status for a file that
// must not be touched (corrupt, newer schema, not ours, a schema that is not the one of its version).
Status Prepare(Database& db, const std::string& path, int busy_timeout_ms) {
  sqlite3_busy_timeout(db.raw(), busy_timeout_ms);
  // Both reads fail for a file that is not a database or whose schema page is corrupt.
  const int64_t version = db.QueryInt("PRAGMA user_version");
  const int64_t objects = db.QueryInt("SELECT count(*) FROM sqlite_schema");
  if (version > kSchemaVersion) {
    return {StatusCode::kFailedPrecondition,
            "database " + path + " has schema version " + std::to_string(version) +
                ", newer than the " + std::to_string(kSchemaVersion) +
                " this build knows; upgrade uwbd (the file was not modified)"};
  }
  if (version < 0 || (version == 0 && objects > 0)) {
    return {StatusCode::kFailedPrecondition,
            "database " + path + " is not a uwbd store (user_version " + std::to_string(version) +
                ", " + std::to_string(objects) + " schema objects); the file was not modified"};
  }
  if (version > 0) {
    if (const std::string check = QuickCheck(db); check != "ok") {
      return {StatusCode::kDataLoss, "database " + path + " is corrupt (integrity check: " + check +
                                         "); the file was not modified: restore it from a backup"};
    }
    if (const std::string diff = SchemaDifference(db, static_cast<int>(version)); !diff.empty()) {
      return {StatusCode::kDataLoss,
              "database " + path + " does not have the schema of version " + std::to_string(version) +
                  ": " + diff + "; the file was not modified: restore it from a backup"};
    }
  }
  {
    Statement wal(db.raw(), "PRAGMA journal_mode=WAL");
    if (!wal.Step() || wal.Text(0) != "wal") {
      return {StatusCode::kUnavailable, "database " + path + ": cannot switch to WAL journal mode"};
    }
  }  // finalized before the migrations' transactions
  db.Exec("PRAGMA foreign_keys=ON");
  const int applied = ApplyMigrations(db, static_cast<int>(version), kSchemaVersion);
  if (applied > 0) {
    spdlog::info("store {}: migrated schema from version {} to {}", path, version, kSchemaVersion);
  }
  return Status::Ok();
}

// Closes a refused file. A WAL that an earlier run left (`had_wal`) stays as it is: no checkpoint
// on close, so none of its frames is copied into the main file. Without one, the close removes the
// empty -wal/-shm that opening the file created (a checkpoint of an empty WAL writes nothing).
void CloseUntouched(std::unique_ptr<Database>& db, bool had_wal) {
  if (db && had_wal) sqlite3_db_config(db->raw(), SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
  db.reset();
}

}  // namespace

Result<std::unique_ptr<Store>> Store::Open(const std::string& path, StoreOptions options) {
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  if (!exists && !options.create_if_missing) {
    return Status(StatusCode::kNotFound, "database " + path + " does not exist");
  }
  if (options.position_batch_size == 0) options.position_batch_size = 1;
  int lock_fd = -1;
  if (options.lock_file) {
    Status error;
    lock_fd = TakeLock(path + ".lock", error);
    if (lock_fd < 0) return error;
  }
  struct stat wal_st {};
  const bool had_wal = ::stat((path + "-wal").c_str(), &wal_st) == 0 && wal_st.st_size > 0;
  std::unique_ptr<Database> db;
  try {
    db = Database::Open(path, options.create_if_missing);
    if (Status s = Prepare(*db, path, options.busy_timeout_ms); !s.ok()) {
      CloseUntouched(db, had_wal);
      if (lock_fd >= 0) ::close(lock_fd);
      return s;
    }
    return std::unique_ptr<Store>(new Store(path, std::move(options), std::move(db), lock_fd));
  } catch (const SqliteError& e) {
    CloseUntouched(db, had_wal);
    if (lock_fd >= 0) ::close(lock_fd);
    Status s = FromSqlite(e, "open database " + path);
    if (s.code() == StatusCode::kDataLoss) {
      return Status(s.code(), std::string(s.message()) + "; the file is corrupt or not a database and was "
                                                 "not modified");
    }
    return s;
  }
}

Result<int64_t> Store::CountApprovedDevices(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return int64_t{0};
  // Without a WAL the main file is complete: read it as immutable, which creates no -wal/-shm.
  // With one (uwbd running, or a crash), read through it: those files exist already.
  struct stat wal {};
  const bool has_wal = ::stat((path + "-wal").c_str(), &wal) == 0 && wal.st_size > 0;
  try {
    std::unique_ptr<Database> db = Database::OpenReadOnly(path, !has_wal);
    if (db->QueryInt("PRAGMA user_version") == 0) return int64_t{0};
    return db->QueryInt("SELECT count(*) FROM devices WHERE state = 'approved'");
  } catch (const SqliteError& e) {
    return FromSqlite(e, "read database " + path);
  }
}

Store::Store(std::string path, StoreOptions options, std::unique_ptr<Database> db, int lock_fd)
    : path_(std::move(path)), options_(std::move(options)), db_(std::move(db)), lock_fd_(lock_fd) {
  pending_positions_.reserve(options_.position_batch_size);
}

Store::~Store() {
  try {
    FlushLocked();
  } catch (const SqliteError& e) {
    spdlog::error("store {}: final flush failed, {} samples lost: {}", path_,
                  pending_positions_.size(), e.what());
  }
  db_.reset();
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

int64_t Store::Now() const {
  if (options_.now_ms) return options_.now_ms();
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int Store::schema_version() const {
  try {
    return static_cast<int>(db_->QueryInt("PRAGMA user_version"));
  } catch (const SqliteError&) {
    return -1;
  }
}

Status Store::FlushPositions() {
  return store_internal::Guard("flush positions", [&]() -> Status {
    FlushLocked();
    return Status::Ok();
  });
}

void Store::FlushLocked() {
  if (pending_positions_.empty() && pending_touches_.empty()) return;
  // The newest sample per (tag, source) in this batch feeds position_latest.
  std::map<std::pair<uint64_t, uint8_t>, const PositionRecord*> newest;
  for (const PositionRecord& p : pending_positions_) {
    auto [it, inserted] = newest.try_emplace({p.tag_id, static_cast<uint8_t>(p.source)}, &p);
    if (!inserted && it->second->t_ns <= p.t_ns) it->second = &p;
  }
  auto bind_sample = [](Statement& s, const PositionRecord& p) {
    s.Bind(1, ToDb(p.tag_id));
    s.Bind(2, p.t_ns);
    s.Bind(3, static_cast<int64_t>(p.source));
    s.Bind(4, p.x_m);
    s.Bind(5, p.y_m);
    s.Bind(6, p.z_m);
    for (int i = 0; i < 6; ++i) s.Bind(7 + i, p.cov_m2[static_cast<size_t>(i)]);
    s.Bind(13, p.quality);
  };
  Transaction txn(*db_, Durability::kNormal);
  for (const PositionRecord& p : pending_positions_) {
    auto s = db_->Prepare(
        "INSERT OR REPLACE INTO position_history(tag_id, t_ns, source, x_m, y_m, z_m, cxx, cxy, cxz,"
        " cyy, cyz, czz, quality) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)");
    bind_sample(*s, p);
    s->Run();
  }
  for (const auto& [key, p] : newest) {
    auto s = db_->Prepare(
        "INSERT INTO position_latest(tag_id, t_ns, source, x_m, y_m, z_m, cxx, cxy, cxz, cyy, cyz,"
        " czz, quality) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)"
        " ON CONFLICT(tag_id, source) DO UPDATE SET t_ns = excluded.t_ns, x_m = excluded.x_m,"
        " y_m = excluded.y_m, z_m = excluded.z_m, cxx = excluded.cxx, cxy = excluded.cxy,"
        " cxz = excluded.cxz, cyy = excluded.cyy, cyz = excluded.cyz, czz = excluded.czz,"
        " quality = excluded.quality WHERE excluded.t_ns >= position_latest.t_ns");
    bind_sample(*s, *p);
    s->Run();
  }
  for (const auto& [device_id, touch] : pending_touches_) {
    auto s = db_->Prepare(
        "UPDATE devices SET last_seen_ms = max(coalesce(last_seen_ms, ?1), ?1),"
        " firmware_version = coalesce(?2, firmware_version) WHERE device_id = ?3");
    s->Bind(1, touch.seen_at_ms);
    s->Bind(2, touch.firmware_version);
    s->Bind(3, ToDb(device_id));
    s->Run();
  }
  txn.Commit();
  pending_positions_.clear();
  pending_touches_.clear();
}

}  // namespace uwb
