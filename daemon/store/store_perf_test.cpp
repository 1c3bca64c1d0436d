// Start-up cost: open a database holding 10 000 devices and load every device and anchor.
#include <gtest/gtest.h>

#include <chrono>
#include <iostream>

#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::MakeAnchor;
using testing_util::MustOpen;
using testing_util::TempDir;

TEST(StorePerf, OpenAndLoadTenThousandDevices) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  constexpr int kDevices = 10'000;
  constexpr int kAnchorCount = 64;
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    std::vector<SurveyRow> rows;
    for (int i = 0; i < kAnchorCount; ++i) {
      rows.push_back({"A" + std::to_string(i), 1.0 * i, 2.0, 2.5, std::nullopt,
                      static_cast<uint64_t>(i), i + 2});
    }
    ASSERT_TRUE(store->ImportSurvey(rows, SurveyImportMode::kAddMissingOnly, "bench").ok());
  }
  {
    // One burst of Hellos in one FULL-sync transaction (10 000 separate calls would mostly measure
    // this disk's fsync latency, not start-up).
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    std::vector<DeviceHello> hellos(kDevices);
    for (int i = 0; i < kDevices; ++i) {
      DeviceHello& h = hellos[static_cast<size_t>(i)];
      h.device_id = 0x1000000000000000ull + static_cast<uint64_t>(i);
      h.public_key.fill(static_cast<uint8_t>(i));
      h.firmware_version = "1.2.3";
      h.seen_at_ms = 1'700'000'000'000 + i;
    }
    auto r = store->UpsertDevicesPending(hellos);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    for (const auto& one : *r) ASSERT_TRUE(one.ok()) << one.status().ToString();
    for (int i = 0; i < 20; ++i) {  // a few approved ones, so both states are present
      ASSERT_TRUE(store->ApproveDevice(hellos[static_cast<size_t>(i)].device_id,
                                       static_cast<uint16_t>(i + 1), DeviceRole::kTag).ok());
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  const auto t1 = std::chrono::steady_clock::now();
  auto devices = store->ListDevices();
  auto anchors = store->ListAnchors();
  const auto t2 = std::chrono::steady_clock::now();
  ASSERT_TRUE(devices.ok());
  ASSERT_TRUE(anchors.ok());
  EXPECT_EQ(devices->size(), static_cast<size_t>(kDevices));
  EXPECT_EQ(anchors->size(), static_cast<size_t>(kAnchorCount));
  EXPECT_EQ(devices->back().firmware_version, "1.2.3");
  EXPECT_EQ(store->ListDevices(DeviceState::kPending)->size(), static_cast<size_t>(kDevices - 20));
  auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
  std::cout << "open " << ms(t1 - t0) << " ms, load " << kDevices << " devices + " << kAnchorCount
            << " anchors " << ms(t2 - t1) << " ms\n";
  // The time is printed for information only; the start-up claim is measured by bench/store_bench.
}

}  // namespace
}  // namespace uwb
