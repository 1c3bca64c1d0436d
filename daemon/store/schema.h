// The store's schema as an ordered list of migrations, applied by PRAGMA user_version.
//
// Each migration takes a database at the previous one's user_version to its own (strictly
// increasing, contiguous 1..kSchemaVersion). Each runs in its own
// transaction (synchronous=FULL) together with the user_version update, so a crash leaves the file
// at a whole version. Append new migrations at the end; never edit a released one.
// Thread-safety: functions operate on the Database they are given (see sqlite_db.h).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "daemon/store/sqlite_db.h"

namespace uwb {

struct Migration {
  int version;      // user_version after this migration
  const char* sql;  // one or more statements
};

// Every migration, in order; Migrations().back().version == kSchemaVersion.
std::span<const Migration> Migrations();
inline constexpr int kSchemaVersion = 12;

// Applies the migrations above `from` up to `to` (REQUIRES from <= to <= kSchemaVersion).
// Returns the number applied. Throws SqliteError.
int ApplyMigrations(Database& db, int from, int to);

// Compares the schema of `db` (read only) with what the migrations up to `version` create (built
// in an in-memory database): every table, index, view and trigger by name and type, and every
// table's columns (name, declared type, NOT NULL, default, primary key). SQLite's own objects
// (sqlite_*) are ignored. Returns "" when they match, else the first difference, e.g.
// "table devices has no column hardware_revision". Throws SqliteError.
std::string SchemaDifference(Database& db, int version);

}  // namespace uwb
