// SimBootLoader: the simulated board's reset picks the slot from the firmware's boot control
// record, and the image booted decides the simulator conventions (UWBSIM:NO-RADIO).
#include "firmware/sim/sim_boot_loader.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"
#include "firmware/app/board.h"
#include "firmware/app/boot_control.h"
#include "firmware/sim/world.h"

namespace uwb::sim {
namespace {

Scenario PaperRoom() {
  ScenarioOrError r = LoadScenario(std::string(UWB_SIM_SCENARIO_DIR) + "/paper-room.toml");
  EXPECT_TRUE(r.ok());
  return r.scenario();
}

// Writes a signed image with `payload` into `slot` and marks it for a trial boot.
void InstallTrial(Board& b, int slot, const std::string& payload, ota::FirmwareVersion version) {
  ota::ReleasePublicKey pub{};
  ota::ReleaseSecretKey sec{};
  ASSERT_TRUE(ota::GenerateReleaseKey(&pub, &sec).ok());
  ota::ImageHeader h;
  h.hardware_revision = 1;
  h.version = version;
  h.payload_size = uint32_t(payload.size());
  ota::ImagePayloadHasher hasher;
  hasher.Update(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(payload.data()), payload.size()));
  h.payload_sha256 = hasher.Finish();
  ASSERT_TRUE(ota::SignImageHeader(&h, sec).ok());
  const ota::HeaderBytes hb = ota::EncodeImageHeader(h);
  ASSERT_TRUE(b.flash.Erase(slot).ok());
  ASSERT_TRUE(b.flash.Write(slot, 0, hb.data(), hb.size()).ok());
  ASSERT_TRUE(b.flash.Write(slot, hb.size(), reinterpret_cast<const uint8_t*>(payload.data()), payload.size()).ok());
  BootControl control(&b.storage, kBootControlStorageOffset);
  BootRecord r = control.Load(b.flash.RunningSlot());
  r.trial_slot = uint8_t(slot);
  r.trial_boots = 0;
  r.trial_image_id = 9;
  r.trial_version = version;
  ASSERT_TRUE(control.Save(r).ok());
}

TEST(SimBootLoader, FactoryBootRunsSlotZeroWithTheFactoryVersion) {
  World w(PaperRoom());
  Board& b = w.board(0);
  SimBootLoader loader(&b.flash, &b.storage, kBootControlStorageOffset, &b.radio);
  EXPECT_EQ(loader.Reset(), 0);
  EXPECT_EQ(b.flash.RunningSlot(), 0);
  const ota::FirmwareVersion v = SlotVersion(b.flash, 0, ota::FirmwareVersion{0, 1, 0});
  EXPECT_EQ(ota::CompareVersions(v, ota::FirmwareVersion{0, 1, 0}), 0);
  EXPECT_FALSE(b.radio.down());
}

TEST(SimBootLoader, NoRadioImageBootsOnTrialWithoutRadioAndAResetRollsBack) {
  ASSERT_TRUE(ProtocolInit().ok());
  World w(PaperRoom());
  Board& b = w.board(0);
  SimBootLoader loader(&b.flash, &b.storage, kBootControlStorageOffset, &b.radio);
  loader.Reset();
  InstallTrial(b, 1, std::string(kSimNoRadioMarker) + " rest of the image", {2, 0, 0});
  EXPECT_EQ(loader.Reset(), 1);  // the trial boot
  const ota::FirmwareVersion v = SlotVersion(b.flash, b.flash.RunningSlot(), ota::FirmwareVersion{0, 1, 0});
  EXPECT_EQ(ota::CompareVersions(v, ota::FirmwareVersion{2, 0, 0}), 0) << "the version is the booted header's";
  EXPECT_TRUE(b.radio.down());
  EXPECT_EQ(b.radio.Configure(b.radio.phy()).code(), StatusCode::kUnavailable);
  // The watchdog resets the board before the firmware confirmed the image: the previous slot.
  EXPECT_EQ(loader.Reset(), 0);
  EXPECT_FALSE(b.radio.down());
  EXPECT_TRUE(b.radio.Configure(b.radio.phy()).ok());
  const BootRecord r = BootControl(&b.storage, kBootControlStorageOffset).Load(0);
  EXPECT_EQ(r.trial_slot, kNoSlot);
  EXPECT_EQ(r.last_state, uint8_t(uwb_v1_OtaState_OTA_STATE_ROLLED_BACK));
  EXPECT_EQ(r.last_error, uint8_t(uwb_v1_OtaError_OTA_ERROR_RESET_IN_TRIAL));
  EXPECT_EQ(r.last_image_id, 9u);
  EXPECT_EQ(loader.Reset(), 0) << "never booted again";
}

TEST(SimBootLoader, OrdinaryImageBootsWithTheRadioUpAndADamagedOneIsNotBooted) {
  ASSERT_TRUE(ProtocolInit().ok());
  World w(PaperRoom());
  Board& b = w.board(0);
  SimBootLoader loader(&b.flash, &b.storage, kBootControlStorageOffset, &b.radio);
  loader.Reset();
  InstallTrial(b, 1, "an ordinary image", {1, 1, 0});
  EXPECT_EQ(loader.Reset(), 1);
  EXPECT_FALSE(b.radio.down());
  loader.Reset();  // rolled back (never confirmed)
  InstallTrial(b, 1, "another image", {1, 2, 0});
  const uint8_t zero = 0;
  ASSERT_TRUE(b.flash.Write(1, ota::kImageHeaderBytes + 3, &zero, 1).ok());  // damaged after verification
  EXPECT_EQ(loader.Reset(), 0);
  EXPECT_EQ(BootControl(&b.storage, kBootControlStorageOffset).Load(0).last_error,
            uint8_t(uwb_v1_OtaError_OTA_ERROR_FLASH));
}

}  // namespace
}  // namespace uwb::sim
