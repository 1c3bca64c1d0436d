// A thin RAII layer over the sqlite3 C API: one connection, a cache of prepared statements and
// scoped transactions with an explicit durability level.
//
// Errors: every failing sqlite3 call throws SqliteError (the Store converts it into a Status at
// its API; nothing here is exposed outside daemon/store/).
// Ownership: Database owns the connection and every cached Statement; a StatementUse borrows one
// cached statement and resets it (releasing its read locks) when it goes out of scope, so it must
// not outlive the Database.
// Thread-safety: none. One Database is used by one thread (or strand) at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace uwb {

class SqliteError : public std::runtime_error {
 public:
  SqliteError(int code, int extended_code, const std::string& message)
      : std::runtime_error(message), code_(code), extended_code_(extended_code) {}
  int code() const { return code_; }                    // primary result code, e.g. SQLITE_CORRUPT
  int extended_code() const { return extended_code_; }  // e.g. SQLITE_CONSTRAINT_UNIQUE

 private:
  int code_;
  int extended_code_;
};

// One prepared statement. Bind indices start at 1, column indices at 0 (as in sqlite3).
class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  void Bind(int index, int64_t value);
  void Bind(int index, double value);
  void Bind(int index, std::string_view text);
  void Bind(int index, const char* text) { Bind(index, std::string_view(text)); }
  void BindBlob(int index, std::span<const uint8_t> bytes);
  void BindNull(int index);
  template <typename T>
  void Bind(int index, const std::optional<T>& value) {
    if (value) Bind(index, *value); else BindNull(index);
  }

  // Runs one step: true when a row is available, false when the statement is done.
  bool Step();
  // Steps a statement that returns no rows.
  void Run();
  void Reset();

  bool IsNull(int col) const;
  int64_t Int(int col) const;
  double Real(int col) const;
  std::string Text(int col) const;
  std::vector<uint8_t> Blob(int col) const;
  std::optional<int64_t> OptInt(int col) const;
  std::optional<std::string> OptText(int col) const;

 private:
  [[noreturn]] void Fail(int rc) const;
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// A cached statement in use; resets and clears its bindings on destruction.
class StatementUse {
 public:
  explicit StatementUse(Statement& stmt) : stmt_(&stmt) {}
  ~StatementUse();
  StatementUse(const StatementUse&) = delete;
  StatementUse& operator=(const StatementUse&) = delete;
  Statement* operator->() { return stmt_; }
  Statement& operator*() { return *stmt_; }

 private:
  Statement* stmt_;
};

// PRAGMA synchronous level for the next transaction (WAL mode):
//   kFull   the WAL is fsync'ed at every commit: a committed transaction survives kill -9 and power loss.
//   kNormal the WAL is fsync'ed only at checkpoints: a committed transaction survives kill -9 (it is in
//           the OS page cache) but may be rolled back by a power loss or OS crash.
enum class Durability { kFull, kNormal };

class Database {
 public:
  // Opens (creating if absent when `create` is set) the file at `path`. Throws SqliteError.
  static std::unique_ptr<Database> Open(const std::string& path, bool create);
  // Opens an existing file read-only (SQLITE_OPEN_READONLY: no statement can write). `immutable`
  // also tells SQLite the file cannot change (URI parameter immutable=1): no locks, no -wal/-shm
  // files are created, and a WAL is ignored, so only for a file without one. Throws SqliteError.
  static std::unique_ptr<Database> OpenReadOnly(const std::string& path, bool immutable);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more SQL statements without results.
  void Exec(const char* sql);
  // Returns the cached prepared statement for `sql` (prepared on first use).
  StatementUse Prepare(std::string_view sql);
  // Runs a single-value query (e.g. "PRAGMA user_version") and returns column 0 as an integer.
  int64_t QueryInt(const char* sql);

  void SetSynchronous(Durability durability);
  int64_t LastInsertRowid() const;
  int Changes() const;
  bool InTransaction() const;
  sqlite3* raw() const { return db_; }

 private:
  explicit Database(sqlite3* db) : db_(db) {}
  sqlite3* db_;
  std::optional<Durability> synchronous_;
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache_;
};

// BEGIN IMMEDIATE ... COMMIT with the given durability; rolls back on destruction unless committed.
class Transaction {
 public:
  Transaction(Database& db, Durability durability);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit();

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace uwb
