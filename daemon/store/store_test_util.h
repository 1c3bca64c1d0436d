// Test helpers for daemon/store tests: a temporary directory removed at the end, a settable clock.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>

#include "daemon/store/store.h"

namespace uwb::testing_util {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "uwbd_store_XXXXXX").string();
    char* p = ::mkdtemp(tmpl.data());
    if (p == nullptr) ADD_FAILURE() << "mkdtemp failed";
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A clock the test moves by hand; shared so the store can keep a copy of the function.
struct FakeClock {
  std::shared_ptr<std::atomic<int64_t>> now = std::make_shared<std::atomic<int64_t>>(1'700'000'000'000);
  StoreOptions Options() const {
    StoreOptions o;
    auto n = now;
    o.now_ms = [n] { return n->load(); };
    return o;
  }
  void Advance(int64_t ms) { *now += ms; }
};

inline std::unique_ptr<Store> MustOpen(const std::string& path, StoreOptions options = {}) {
  Result<std::unique_ptr<Store>> r = Store::Open(path, std::move(options));
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return nullptr;
  return std::move(r).value();
}

inline AnchorFields MakeAnchor(const std::string& id, double x, double y, double z) {
  AnchorFields f;
  f.id = id;
  f.x_m = x;
  f.y_m = y;
  f.z_m = z;
  return f;
}

}  // namespace uwb::testing_util
