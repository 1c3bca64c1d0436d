// The firmware Board reaches the platform's flash and BLE through BoardPlatform, on the simulated
// platform of uwbsim (SimFlash, SimBle of every sim::Board).
#include <gtest/gtest.h>

#include <array>
#include <string>

#include "firmware/app/ble_config_codec.h"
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

  // Writes are refused with a reason, and change nothing.
  const Status w = ble.Write(kBleGateway, buf.data(), g.value());
  EXPECT_EQ(w.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(w.message()).find("not supported"), std::string::npos) << w.message();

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

}  // namespace
}  // namespace uwb
