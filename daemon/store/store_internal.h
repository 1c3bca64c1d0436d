// Helpers shared by the store_*.cpp files; not part of the store's API.
#pragma once

#include <cstdint>
#include <cstring>
#include <exception>
#include <new>
#include <string>

#include "daemon/store/sqlite_db.h"
#include "core/common/status.h"

namespace uwb::store_internal {

// Maps an sqlite failure to a store status; `what` names the operation ("add anchor A1").
Status FromSqlite(const SqliteError& e, const std::string& what);

// Runs `f` (returning a Status or Result) and turns a thrown SqliteError or bad_alloc into
// a status, so that no exception leaves a public Store call.
template <typename F>
auto Guard(const std::string& what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const SqliteError& e) {
    return FromSqlite(e, what);
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::kResourceExhausted, what + ": out of memory");
  }
}

// Device ids are u64; SQLite integers are i64. Stored bit for bit.
inline int64_t ToDb(uint64_t v) {
  int64_t out;
  std::memcpy(&out, &v, sizeof out);
  return out;
}
inline uint64_t FromDb(int64_t v) {
  uint64_t out;
  std::memcpy(&out, &v, sizeof out);
  return out;
}

// "0x0123456789abcdef"
std::string DeviceIdText(uint64_t device_id);

}  // namespace uwb::store_internal
