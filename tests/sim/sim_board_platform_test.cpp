// The firmware Board reaches the platform's flash and BLE through BoardPlatform, on the simulated
// platform of uwbsim (SimFlash, SimBle of every sim::Board).
#include <gtest/gtest.h>

#include <array>
#include <string>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"
#include "firmware/app/ble_config_codec.h"
#include "firmware/app/provisioning.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/sim/sim_test_util.h"

namespace uwb {
namespace {

using testing::ScenarioFromFile;

const std::string kScenarioDir = UWB_SCENARIO_DIR;

size_t FirstTag(sim::SimSite& site) {
  for (size_t i = 0; i < site.size(); ++i) {
    if (site.platform(i).role == sim::BoardRole::kTag) return i;
  }
  return site.size();
}

TEST(SimBoardPlatform, BleConfigServiceServesTheRunningConfigAndTheProvisionedGateway) {
  sim::SiteOptions o;
  o.gateway = true;
  o.gateway_public_key.fill(0x5A);
  sim::SimSite site(ScenarioFromFile(kScenarioDir + "/paper-room.toml"), o);
  ASSERT_TRUE(site.Boot().ok());
  const size_t t = FirstTag(site);
  ASSERT_LT(t, site.size());
  sim::SimBle& ble = site.platform(t).ble;
  ASSERT_TRUE(ble.advertising());  // Boot() started the service on the platform's BLE
  ASSERT_TRUE(ble.Connect().ok());

  std::array<uint8_t, hal::kMaxGattValueBytes> buf{};
  const Result<size_t> a = ble.Read(kBleAnchorTable, buf.data(), buf.size());
  ASSERT_TRUE(a.ok()) << a.status().message();
  BleAnchorTable table;
  ASSERT_TRUE(DecodeBleAnchorTable(std::span<const uint8_t>(buf.data(), a.value()), &table).ok());
  const BoardConfig& config = site.firmware(t).config();
  ASSERT_GT(config.anchor_count, 0u);
  ASSERT_EQ(table.count, config.anchor_count);
  for (size_t i = 0; i < table.count; ++i) {
    EXPECT_EQ(table.anchors[i].id, config.anchors[i].id) << i;
    EXPECT_NEAR(table.anchors[i].x_m, config.anchors[i].x_m, 1e-3) << i;
    EXPECT_EQ(table.anchors[i].antenna_delay_ticks, config.anchors[i].antenna_delay_ticks) << i;
  }

  const Result<size_t> g = ble.Read(kBleGateway, buf.data(), buf.size());
  ASSERT_TRUE(g.ok()) << g.status().message();
  BleGatewayInfo info;
  ASSERT_TRUE(DecodeBleGateway(std::span<const uint8_t>(buf.data(), g.value()), &info).ok());
  const BoardProvisioning prov = sim::ScenarioProvisioning(site.platform(t), o);
  EXPECT_EQ(info.endpoint, prov.gateway);
  EXPECT_EQ(info.public_key, o.gateway_public_key);

  // A provisioned board (gateway key pinned) refuses provisioning writes with a reason.
  const Status w = ble.Write(kBleGateway, buf.data(), g.value());
  EXPECT_EQ(w.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(w.message()).find("provisioning window closed"), std::string::npos) << w.message();

  // A reboot restarts the service: the central is dropped, the board advertises again.
  ASSERT_TRUE(site.firmware(t).Boot().ok());
  EXPECT_FALSE(ble.connected());
  EXPECT_TRUE(ble.advertising());
}

TEST(SimBoardPlatform, BoardRunsOnThePlatformFlashAndRefusesOneItCannotRunFrom) {
  sim::SiteOptions o;
  sim::SimSite site(ScenarioFromFile(kScenarioDir + "/paper-room.toml"), o);
  ASSERT_TRUE(site.Boot().ok());
  const size_t t = FirstTag(site);
  ASSERT_LT(t, site.size());
  EXPECT_EQ(site.firmware(t).image_slot(), 0);
  // An update marked slot 1 for the next reset; after the reset the board runs from slot 1.
  sim::SimFlash& flash = site.platform(t).flash;
  ASSERT_TRUE(flash.MarkBoot(1).ok());
  flash.Reboot();
  ASSERT_TRUE(site.firmware(t).Boot().ok());
  EXPECT_EQ(site.firmware(t).image_slot(), 1);

  // The same board on a flash whose running slot does not exist: Boot() names the problem.
  sim::Board& b = site.platform(t);
  sim::SimFlash bad_flash(2, 4096, /*running_slot=*/2);
  BoardPlatform hw;
  hw.radio = &b.radio;
  hw.clock = &b.clock;
  hw.storage = &b.storage;
  hw.flash = &bad_flash;
  Board board(hw, sim::ScenarioProvisioning(b, o));
  const Status st = board.Boot();
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(st.message()).find("platform flash: running slot"), std::string::npos) << st.message();
  // Give the platform back to the site's firmware before `board` goes away.
  ASSERT_TRUE(site.firmware(t).Boot().ok());
}

// The platform's record (the simulated NVS) behind BLE provisioning, as the ESP32 port keeps it.
class RecordStore final : public BleProvisioningStore {
 public:
  BleWifi ReadWifi() override { return BleWifiOf(record); }
  Status Commit(const BleProvisioningEdit& edit) override {
    ++commits;
    return ApplyBleProvisioningEdit(edit, &record);
  }
  ProvisioningRecord record;
  int commits = 0;
};

// A factory-new board provisioned over BLE like a phone would: read its identity, write the
// gateway, Wi-Fi and release keys, commit; after the restart it runs with them and the window is shut.
TEST(SimBoardPlatform, FactoryNewBoardIsProvisionedOverBleWriteThenCommit) {
  ASSERT_TRUE(ProtocolInit().ok());
  sim::World world(ScenarioFromFile(kScenarioDir + "/paper-room.toml"));
  size_t t = 0;
  while (t < world.board_count() && world.board(t).role != sim::BoardRole::kTag) ++t;
  ASSERT_LT(t, world.board_count());
  sim::Board& b = world.board(t);
  RecordStore store;
  store.record.board = sim::FactoryNewProvisioning(b);
  BoardPlatform hw;
  hw.radio = &b.radio;
  hw.clock = &b.clock;
  hw.storage = &b.storage;
  hw.udp = &b.udp;
  hw.io = &b.io;
  hw.flash = &b.flash;
  hw.ble = &b.ble;
  hw.provisioning_store = &store;
  uwb::Board board(hw, store.record.board);
  ASSERT_TRUE(board.Boot().ok());
  ASSERT_TRUE(b.ble.Connect().ok());

  std::array<uint8_t, hal::kMaxGattValueBytes> buf{};
  Result<size_t> n = b.ble.Read(kBleIdentity, buf.data(), buf.size());
  ASSERT_TRUE(n.ok()) << n.status().message();
  BleIdentity id;
  ASSERT_TRUE(DecodeBleIdentity(std::span<const uint8_t>(buf.data(), n.value()), &id).ok());
  EXPECT_EQ(id.device_id, sim::kDeviceIdBase | b.id());
  EXPECT_TRUE(id.has_key) << "the identity key exists from the first boot";
  EXPECT_EQ(id.key, board.session().public_key());
  EXPECT_TRUE(id.window_open);
  EXPECT_FALSE(id.staged);

  BleGatewayInfo gw;
  gw.endpoint = hal::UdpEndpoint{{192, 168, 4, 1}, 7710};
  gw.public_key.fill(0x5A);
  std::array<uint8_t, kBleGatewayBytes> gb{};
  ASSERT_TRUE(EncodeBleGateway(gw, gb).ok());
  ASSERT_TRUE(b.ble.Write(kBleGateway, gb.data(), gb.size()).ok());
  const uint8_t wifi[] = {4, 's', 'i', 't', 'e', 2, 'p', 'w'};
  ASSERT_TRUE(b.ble.Write(kBleWifi, wifi, sizeof wifi).ok());
  ota::ReleasePublicKey rk{};
  ota::ReleaseSecretKey sk{};
  ASSERT_TRUE(ota::GenerateReleaseKey(&rk, &sk).ok());
  std::array<uint8_t, 33> kb{};
  kb[0] = 1;
  std::copy(rk.begin(), rk.end(), kb.begin() + 1);
  std::array<uint8_t, 33> bad{};
  bad[0] = 1;
  bad[1] = 1;  // the identity point: of small order, refused, nothing staged
  const Status refused = b.ble.Write(kBleReleaseKeys, bad.data(), bad.size());
  EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(refused.message()).find("release keys"), std::string::npos) << refused.message();
  ASSERT_TRUE(b.ble.Write(kBleReleaseKeys, kb.data(), kb.size()).ok());
  EXPECT_EQ(store.commits, 0) << "write-then-commit: nothing stored yet";
  n = b.ble.Read(kBleWifi, buf.data(), buf.size());
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n.value(), 6u);  // the staged ssid and password_set, never the password
  const uint8_t commit[1] = {1};
  ASSERT_TRUE(b.ble.Write(kBleCommit, commit, 1).ok());
  EXPECT_EQ(store.commits, 1);
  EXPECT_TRUE(store.record.board.has_gateway);
  EXPECT_EQ(store.record.board.gateway, gw.endpoint);
  EXPECT_EQ(store.record.board.gateway_public_key, gw.public_key);
  EXPECT_STREQ(store.record.wifi_ssid.data(), "site");
  EXPECT_STREQ(store.record.wifi_password.data(), "pw");
  ASSERT_EQ(store.record.board.release_key_count, 1);
  EXPECT_EQ(store.record.board.release_keys[0], rk);

  // The platform restarts the board with the committed record: it keeps its identity key, and the
  // window is shut now that a gateway key is pinned.
  const PublicKey key_before = board.session().public_key();
  board.Reprovision(store.record.board);
  ASSERT_TRUE(board.Boot().ok());
  EXPECT_EQ(board.session().public_key(), key_before);
  EXPECT_EQ(board.provisioning().release_key_count, 1);
  ASSERT_TRUE(b.ble.Connect().ok());
  n = b.ble.Read(kBleIdentity, buf.data(), buf.size());
  ASSERT_TRUE(n.ok());
  ASSERT_TRUE(DecodeBleIdentity(std::span<const uint8_t>(buf.data(), n.value()), &id).ok());
  EXPECT_FALSE(id.window_open);
  EXPECT_EQ(b.ble.Write(kBleWifi, wifi, sizeof wifi).code(), StatusCode::kFailedPrecondition);
  b.clock.SetTimerSink(nullptr);
  b.radio.SetEventSink(nullptr);
  b.clock.CancelTimer();
}

}  // namespace
}  // namespace uwb
