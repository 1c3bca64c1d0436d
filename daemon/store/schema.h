// The store's schema as an ordered list of migrations, applied by PRAGMA user_version.
//
// Migration i (1-based) takes a database at user_version i-1 to user_version i. Each runs in its own
// transaction (synchronous=FULL) together with the user_version update, so a crash leaves the file
// at a whole version. Append new migrations at the end; never edit a released one.
// Thread-safety: functions operate on the Database they are given (see sqlite_db.h).
#pragma once

#include <cstdint>
#include <span>

#include "daemon/store/sqlite_db.h"

namespace uwb {

struct Migration {
  int version;      // user_version after this migration
  const char* sql;  // one or more statements
};

// Every migration, in order; Migrations().back().version == kSchemaVersion.
std::span<const Migration> Migrations();
inline constexpr int kSchemaVersion = 4;

// Applies the migrations above `from` up to `to` (REQUIRES from <= to <= kSchemaVersion).
// Returns the number applied. Throws SqliteError.
int ApplyMigrations(Database& db, int from, int to);

}  // namespace uwb
