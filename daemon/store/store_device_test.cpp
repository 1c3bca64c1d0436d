#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::FakeClock;
using testing_util::MustOpen;
using testing_util::TempDir;

DeviceHello Hello(uint64_t id, uint8_t key_byte, int64_t at_ms) {
  DeviceHello h;
  h.device_id = id;
  h.public_key.fill(key_byte);
  h.firmware_version = "1.0.0";
  h.hardware_revision = "B";
  h.seen_at_ms = at_ms;
  return h;
}

TEST(StoreDevices, EnrollmentLifeCycle) {
  TempDir dir;
  FakeClock clock;
  const std::string path = dir.File("s.db");
  const uint64_t id = 0xFFFFFFFF00000001ull;  // top bit set: must survive SQLite's signed ints
  {
    auto store = MustOpen(path, clock.Options());
    ASSERT_TRUE(store);
    auto hello = store->UpsertDevicePending(Hello(id, 0xAB, 100));
    ASSERT_TRUE(hello.ok()) << hello.status().ToString();
    EXPECT_TRUE(hello->created);
    EXPECT_EQ(hello->device.device_id, id);
    EXPECT_EQ(hello->device.state, DeviceState::kPending);
    EXPECT_EQ(hello->device.public_key[31], 0xAB);
    EXPECT_FALSE(hello->device.short_address.has_value());
    EXPECT_EQ(hello->device.last_seen_ms, 100);
    EXPECT_EQ(hello->device.hardware_revision, "B");

    // A second Hello of a pending board refreshes it (and may carry a new key).
    auto again = store->UpsertDevicePending(Hello(id, 0xAC, 200));
    ASSERT_TRUE(again.ok());
    EXPECT_FALSE(again->created);
    EXPECT_EQ(again->device.public_key[0], 0xAC);
    EXPECT_EQ(again->device.last_seen_ms, 200);

    auto approved = store->ApproveDevice(id, 0x0012, DeviceRole::kTag);
    ASSERT_TRUE(approved.ok()) << approved.status().ToString();
    EXPECT_EQ(approved->state, DeviceState::kApproved);
    EXPECT_EQ(approved->short_address, 0x0012);
    EXPECT_EQ(approved->role, DeviceRole::kTag);

    // An approved board that comes back with another key is refused.
    auto impostor = store->UpsertDevicePending(Hello(id, 0x01, 300));
    EXPECT_EQ(impostor.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(std::string(impostor.status().message()).find("public_key"), std::string::npos);
    EXPECT_EQ(store->GetDevice(id)->public_key[0], 0xAC);

    // Duplicate short address names the holder.
    ASSERT_TRUE(store->UpsertDevicePending(Hello(2, 0x02, 300)).ok());
    auto dup = store->ApproveDevice(2, 0x0012, DeviceRole::kAnchor);
    EXPECT_EQ(dup.status().code(), StatusCode::kAlreadyExists);
    EXPECT_NE(std::string(dup.status().message()).find("0x0012"), std::string::npos);
    EXPECT_NE(std::string(dup.status().message()).find("0xffffffff00000001"), std::string::npos)
        << dup.status().message();
    auto none = store->ApproveDevice(2, 0, DeviceRole::kAnchor);  // a board refuses anchor id 0
    EXPECT_EQ(none.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(none.status().message()).find("short_address 0 is outside 1..65534"), std::string::npos)
        << none.status().message();
    EXPECT_EQ(store->ApproveDevice(2, 0xFFFF, DeviceRole::kAnchor).status().code(),
              StatusCode::kInvalidArgument);
    EXPECT_EQ(store->ApproveDevice(99, 0x0099, DeviceRole::kTag).status().code(),
              StatusCode::kNotFound);

    // Reject frees the short address, which device 2 can then take.
    auto rejected = store->RejectDevice(id);
    ASSERT_TRUE(rejected.ok());
    EXPECT_EQ(rejected->state, DeviceState::kRejected);
    EXPECT_FALSE(rejected->short_address.has_value());
    ASSERT_TRUE(store->ApproveDevice(2, 0x0012, DeviceRole::kAnchor).ok());
    auto role = store->SetDeviceRole(2, DeviceRole::kTag);
    ASSERT_TRUE(role.ok());
    EXPECT_EQ(role->role, DeviceRole::kTag);

    // Config acks: accepted raises, refused keeps the acked revision and records the reason.
    ASSERT_TRUE(store->SetAckedRevision(2, 5, ConfigOutcome::kAccepted).ok());
    ASSERT_TRUE(store->SetAckedRevision(2, 3, ConfigOutcome::kAccepted).ok());  // late ack
    auto refused = store->SetAckedRevision(2, 6, ConfigOutcome::kRefused, "slot out of range");
    ASSERT_TRUE(refused.ok());
    EXPECT_EQ(refused->acked_revision, 5);
    EXPECT_EQ(refused->last_result_revision, 6);
    EXPECT_EQ(refused->last_config_result, ConfigOutcome::kRefused);
    EXPECT_EQ(refused->last_config_error, "slot out of range");
    EXPECT_EQ(store->SetAckedRevision(77, 1, ConfigOutcome::kAccepted).status().code(),
              StatusCode::kNotFound);

    auto pending = store->ListDevices(DeviceState::kPending);
    ASSERT_TRUE(pending.ok());
    EXPECT_TRUE(pending->empty());
    EXPECT_EQ(store->ListDevices(DeviceState::kRejected)->size(), 1u);
  }
  // Reopen keeps everything.
  auto store = MustOpen(path, clock.Options());
  ASSERT_TRUE(store);
  auto all = store->ListDevices();
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 2u);
  auto d2 = store->GetDevice(2);
  ASSERT_TRUE(d2.ok());
  EXPECT_EQ(d2->state, DeviceState::kApproved);
  EXPECT_EQ(d2->short_address, 0x0012);
  EXPECT_EQ(d2->acked_revision, 5);
  EXPECT_EQ(d2->last_config_error, "slot out of range");
  EXPECT_EQ(store->GetDevice(id)->state, DeviceState::kRejected);
}

TEST(StoreDevices, TouchIsBufferedVisibleAndFlushed) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->UpsertDevicePending(Hello(5, 1, 1000)).ok());
    store->TouchDevice(5, 2000, std::string("1.1.0"));
    store->TouchDevice(5, 1500);  // out of order: last seen never goes back
    store->TouchDevice(404, 2000);  // unknown: dropped at flush
    auto d = store->GetDevice(5);
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d->last_seen_ms, 2000);
    EXPECT_EQ(d->firmware_version, "1.1.0");
    EXPECT_EQ(store->ListDevices()->front().last_seen_ms, 2000);
    ASSERT_TRUE(store->FlushPositions().ok());
    store->TouchDevice(5, 3000);
  }  // destructor flushes the last touch
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  auto d = store->GetDevice(5);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->last_seen_ms, 3000);
  EXPECT_EQ(d->firmware_version, "1.1.0");
  EXPECT_EQ(store->GetDevice(404).status().code(), StatusCode::kNotFound);
}

TEST(StoreDevices, HelloBurstInOneTransaction) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->UpsertDevicePending(Hello(1, 0x11, 10)).ok());
    ASSERT_TRUE(store->ApproveDevice(1, 1, DeviceRole::kAnchor).ok());
    const DeviceHello burst[] = {Hello(1, 0x99, 20), Hello(2, 0x22, 20), Hello(3, 0x33, 20)};
    auto r = store->UpsertDevicesPending(burst);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_EQ(r->size(), 3u);
    EXPECT_EQ((*r)[0].status().code(), StatusCode::kFailedPrecondition);  // key changed
    ASSERT_TRUE((*r)[1].ok());
    EXPECT_TRUE((*r)[1]->created);
    ASSERT_TRUE((*r)[2].ok());
  }
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->ListDevices()->size(), 3u);
  EXPECT_EQ(store->GetDevice(1)->public_key[0], 0x11);
  EXPECT_EQ(store->GetDevice(1)->last_seen_ms, 10);
  EXPECT_EQ(store->GetDevice(3)->state, DeviceState::kPending);
}

}  // namespace
}  // namespace uwb

namespace uwb {
namespace {

std::string FileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// uwbd's gateway-key check reads this before the store is opened: it must not change anything.
TEST(StoreDevices, CountApprovedDevicesReadsWithoutWritingOrCreatingFiles) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  EXPECT_EQ(Store::CountApprovedDevices(path).value(), 0);  // no file yet
  EXPECT_FALSE(std::filesystem::exists(path));
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    for (uint64_t id : {1u, 2u, 3u}) ASSERT_TRUE(store->UpsertDevicePending(Hello(id, 1, 10)).ok());
    ASSERT_TRUE(store->ApproveDevice(1, 1, DeviceRole::kTag).ok());
    ASSERT_TRUE(store->ApproveDevice(2, 2, DeviceRole::kAnchor).ok());
    // While the store is open (WAL in use) the count reads through the WAL.
    EXPECT_EQ(Store::CountApprovedDevices(path).value(), 2);
  }
  ASSERT_FALSE(std::filesystem::exists(path + "-wal"));
  const std::string before = FileBytes(path);
  auto n = Store::CountApprovedDevices(path);
  ASSERT_TRUE(n.ok()) << n.status().ToString();
  EXPECT_EQ(n.value(), 2);
  EXPECT_EQ(FileBytes(path), before);
  EXPECT_FALSE(std::filesystem::exists(path + "-wal"));
  EXPECT_FALSE(std::filesystem::exists(path + "-shm"));
  // A file that is not a database is an error, not "no boards".
  std::ofstream(dir.File("junk.db"), std::ios::binary) << std::string(8192, 'x');
  EXPECT_EQ(Store::CountApprovedDevices(dir.File("junk.db")).status().code(), StatusCode::kDataLoss);
}

}  // namespace
}  // namespace uwb

namespace uwb {
namespace {

// Issue 13 (tag calibration): a board's own antenna delay, its BoardSettings sequences and the
// audit history (who, when, before, after), surviving a reopen.
TEST(StoreDevices, AntennaDelayWithSequenceAckAndHistory) {
  TempDir dir;
  FakeClock clock;
  const std::string path = dir.File("s.db");
  const uint64_t id = 0xFFFFFFFF00000007ull;
  {
    auto store = MustOpen(path, clock.Options());
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->UpsertDevicePending(Hello(id, 0x11, 100)).ok());
    Result<DeviceRecord> d = store->GetDevice(id);
    ASSERT_TRUE(d.ok());
    EXPECT_FALSE(d->antenna_delay_ticks);
    EXPECT_EQ(d->settings_sequence, 0u);
    d = store->SetDeviceAntennaDelay(id, 16402, "ops", "tag calibration 5 at (1.000, 2.000, 1.000) m");
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    EXPECT_EQ(d->antenna_delay_ticks, uint16_t{16402});
    EXPECT_EQ(d->settings_sequence, 1u);
    EXPECT_EQ(d->settings_acked_sequence, 0u);
    d = store->SetDeviceAntennaDelay(id, 16399, "ops2", "tag calibration 6");
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d->settings_sequence, 2u);
    d = store->SetSettingsAcked(id, 2);
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d->settings_acked_sequence, 2u);
    EXPECT_EQ(store->SetDeviceAntennaDelay(42, 1, "x", "y").status().code(), StatusCode::kNotFound);
    EXPECT_EQ(store->SetSettingsAcked(42, 1).status().code(), StatusCode::kNotFound);
  }
  auto store = MustOpen(path, clock.Options());
  ASSERT_TRUE(store);
  Result<DeviceRecord> d = store->GetDevice(id);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->antenna_delay_ticks, uint16_t{16399});
  EXPECT_EQ(d->settings_sequence, 2u);
  EXPECT_EQ(d->settings_acked_sequence, 2u);
  Result<std::vector<DeviceHistoryEntry>> h = store->DeviceHistory(id);
  ASSERT_TRUE(h.ok());
  ASSERT_EQ(h->size(), 2u);
  EXPECT_EQ((*h)[0].who, "ops");
  EXPECT_EQ((*h)[0].changes_json,
            R"({"antenna_delay_ticks":{"new":16402,"old":null},"method":"tag calibration 5 at (1.000, 2.000, 1.000) m"})");
  EXPECT_EQ((*h)[1].changes_json, R"({"antenna_delay_ticks":{"new":16399,"old":16402},"method":"tag calibration 6"})");
  EXPECT_LT((*h)[0].seq, (*h)[1].seq);
  EXPECT_GT((*h)[1].at_ms, 0);
}

}  // namespace
}  // namespace uwb
