// SimSite: every board of a scenario running the portable firmware (firmware/app Board) on the
// simulated platform of a sim::World. Host-only.
//
// Provisioning per board (SiteOptions): device id kDeviceIdBase | board id; anchors and tags know
// their short address (= scenario id) when preconfigured, else wait for the gateway's Welcome;
// calibrated antenna delays (the board's true ones, rounded; an anchor's config entry carries the
// mean of its TX and RX delay, which leaves every TWR sum exact) or the nominal 16385.
// Preconfigured boards get ScenarioConfig() written to storage before Boot(): the surveyed anchor
// positions, the scenario's method, and a TDMA superframe of 1 / ranging.rate_hz with one slot per
// tag in scenario order; 2D filter at the tag's height when the anchors are coplanar.
//
// Ownership: the site owns the World and the firmware boards; observer/sinks are borrowed.
// Not thread-safe: one simulation thread.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/protocol/session_keys.h"
#include "firmware/app/board.h"
#include "firmware/app/board_config.h"
#include "firmware/sim/scenario.h"
#include "firmware/sim/sim_boot_loader.h"
#include "firmware/sim/world.h"

namespace uwb::sim {

inline constexpr uint64_t kDeviceIdBase = 0xDECA000000000000ull;

// What the firmware's hal::Radio is: the direct SimRadio, or the real DW3000 driver over the
// register-level model (firmware/sim/dw3000_model), both on the same Medium.
enum class SiteRadio : uint8_t { kSim, kDw3000 };

class Dw3000SimBoard;

struct SiteOptions {
  bool preconfigured = true;
  bool calibrated_antenna_delays = false;
  bool gateway = false;  // boards talk to a gateway through their SimUdp
  PublicKey gateway_public_key{};
  // Smallest TDMA slot; the superframe is divided into max(tags, 1) slots of at least this.
  uint32_t min_slot_length_us = 2000;
  SiteRadio radio = SiteRadio::kSim;
  // Scenario ids of boards that start factory-new: FactoryNewProvisioning (no gateway, no keys,
  // the default role), no stored config; they are provisioned over their console (PtyConsole).
  std::vector<uint32_t> factory_new;
  // Firmware updates (issue 14): every board gets its SimFlash (slots of flash_slot_bytes; 0 keeps
  // SimFlash's 64 KiB), a SimBootLoader and a platform reset, and trusts these release keys (at
  // most kMaxReleaseKeys; none: every OtaOffer is refused SIGNATURE).
  std::vector<ota::ReleasePublicKey> release_keys;
  uint16_t hardware_revision = 1;
  size_t flash_slot_bytes = 0;
  uint32_t ota_health_check_ms = 30'000;
};

// What a factory-new board starts with: the record's defaults (provisioning.h) and its device id
// kDeviceIdBase | board id (on the ESP32 port: the eFuse MAC).
BoardProvisioning FactoryNewProvisioning(Board& board);
bool IsFactoryNew(const SiteOptions& options, uint32_t board_id);

// The config a preconfigured board of `scenario` starts with (`calibrated` as in SiteOptions;
// `tag_slot` = the tag's index among the scenario's tags, 0 for anchors). When the anchors are
// within 1 m of one height (z unobservable) and `tag_height_m` is given, the filter is set to
// fixed-height mode at that height.
BoardConfig ScenarioConfig(World& world, bool calibrated, uint32_t tag_slot,
                           uint32_t min_slot_length_us = 2000,
                           std::optional<double> tag_height_m = std::nullopt);
BoardProvisioning ScenarioProvisioning(Board& board, const SiteOptions& options);
// The configured (surveyed) anchor delay used in configs: mean of true TX/RX when calibrated.
uint16_t ConfiguredAnchorDelay(Board& anchor_board, bool calibrated);

class SimSite {
 public:
  SimSite(const Scenario& scenario, const SiteOptions& options);
  SimSite(const SimSite&) = delete;
  SimSite& operator=(const SimSite&) = delete;
  ~SimSite();

  // Provisions (storage) and boots every board: the boot loader runs first (SimBootLoader), then
  // the firmware. The first error is returned (with SiteRadio::kDw3000 that includes a driver
  // bring-up failure, naming the board).
  Status Boot();
  // Resets board i now, as the watchdog or a power cycle would: the firmware's RAM is gone, the
  // boot loader picks the slot (a trial image not yet confirmed -> the previous one), and a new
  // firmware Board boots from storage. The firmware's own resets (hal::Reset: OTA_APPLY, a failed
  // trial) come here too, as an event at the time they were requested. Returns Boot()'s status.
  Status ResetBoard(size_t i);
  uint32_t resets(size_t i) const { return boot_loaders_[i]->resets(); }
  void SetObserver(BoardObserver* observer);

  World& world() { return *world_; }
  size_t size() const { return firmware_.size(); }
  uwb::Board& firmware(size_t i) { return *firmware_[i]; }
  Board& platform(size_t i) { return world_->board(i); }
  // Board i's DW3000 driver + model (SiteRadio::kDw3000), else null.
  Dw3000SimBoard* dw3000(size_t i) { return i < dw3000_.size() ? dw3000_[i].get() : nullptr; }

 private:
  class BoardReset;
  void ScheduleReset(size_t i);

  SiteOptions options_;
  std::unique_ptr<World> world_;
  BoardObserver* observer_ = nullptr;
  std::vector<BoardPlatform> platforms_;
  std::vector<BoardProvisioning> provisioning_;
  std::vector<std::unique_ptr<SimBootLoader>> boot_loaders_;
  std::vector<std::unique_ptr<BoardReset>> resets_;
  std::vector<std::unique_ptr<Dw3000SimBoard>> dw3000_;  // SiteRadio::kDw3000 only
  Status radio_status_;
  std::vector<std::unique_ptr<uwb::Board>> firmware_;
};

}  // namespace uwb::sim
