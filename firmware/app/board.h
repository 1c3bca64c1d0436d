// Board: the whole portable firmware of one board (tag or anchor) on the hal interfaces.
//
// It is the radio's event sink and the clock's timer sink and multiplexes the one platform timer
// between the ranging state machine, the gateway session (UDP polling, Hello, Heartbeat), identify
// and reboot deadlines. Boot():
//   1. with platform flash: checks its image slots (>= 2, the running one valid);
//   2. loads the last good config from storage (RecordStore of its ConfigPush parts' bytes, else the
//      legacy single-ConfigPush record; none = factory);
//   3. starts the GatewaySession if a gateway is provisioned (Hello until Welcome);
//   4. configures the radio (PHY, antenna delays) and starts the role: an anchor answers polls as
//      soon as it has a short address; a tag ranges in its TDMA slot once it has a config with
//      anchors;
//   5. with platform BLE: (re)starts the BLE config service (ble_config_codec.h). Its reads serve
//      the running config's anchors (the first kMaxBleAnchors) and the provisioned gateway (all
//      zero when none); its writes are refused (kFailedPrecondition) until BLE provisioning is
//      designed.
// A ConfigPush is validated (ConfigFromPush), persisted, acked and applied between rounds; a bad
// or stale one is refused and the running config stays. A TagSchedule (tag_schedule.h; a tag's own
// slot, rate and anchor set) is validated against the newest config (TagScheduleFromProto), acked
// and applied between rounds; it is held in RAM only: a reboot and a ConfigPush with a new revision
// drop it (the tag ranges as the ConfigPush says again). Its sequence must grow within one config
// revision and boot: an older one is STALE; the same one again is acked APPLIED without re-applying
// when it carries the same schedule (the ack was lost), STALE otherwise. An anchor answers every
// TagSchedule UNSUPPORTED. An anchor whose config carries a calibration plan naming it
// (ConfigPush.calibration) lends its radio to an AnchorCalibration in its calibration slots (DS-TWR
// initiator towards the other anchors, anchor_calibration.h) and responds the rest of the time.
// Commands: REBOOT (re-runs Boot() after
// duration_ms), IDENTIFY (LED 0 for duration_ms), START/STOP_RANGING, SEND_HEARTBEAT,
// FACTORY_RESET (forget identity and config, reboot), OTA_APPLY (READY image: platform reset into
// it on trial after duration_ms; UNSUPPORTED without flash and reset, REJECTED when not READY),
// OTA_ABORT (drops the download, or rolls a trial back now).
// Firmware updates (with platform flash and reset): OtaOffer / OtaChunk go to the OtaAgent
// (ota_agent.h); the Hello's firmware_version is the running slot's image header's (the factory
// kFirmwareVersion without one). On trial the health check passes when the session is up, a
// ConfigPush was acked APPLIED since boot (the gateway re-pushes its config to a board reporting
// TRIAL), and the anchor answered a poll / the tag had a round with ranges, within
// ota_health_check_ms; otherwise the board resets and the boot loader boots the previous image.
//
// BoardSettings (board_settings.h; a tag's own antenna delay) are validated, persisted, acked, and
// applied to the radio (TX and RX delay) at once, or after the round in flight; they survive a
// reboot (a tag with none runs its provisioned delays). An anchor answers them UNSUPPORTED (its delay
// is its ConfigPush anchor table entry). FACTORY_RESET forgets them too.
// Storage layout: identity records at 0 (2 x 128 bytes), legacy config records at 256 (2 x 1280
// bytes), boot control at 2816 (2 x 64), OTA download progress at 2944 (2 x 192), board settings at
// 3328 (2 x 32), config records at 3392 (2 x kConfigRecordSlotBytes); kBoardStorageBytes in all.
// A ConfigPush is a part of a revision (config_assembly.h): the revision is validated, persisted,
// acked and applied once every part has arrived; until then no ConfigAck.
// Memory: fixed size, no heap after construction. Threading: one execution context; all hal
// objects are borrowed and must outlive the board.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/ota/firmware_image.h"
#include "core/protocol/session_keys.h"
#include "firmware/app/anchor_calibration.h"
#include "firmware/app/anchor_responder.h"
#include "firmware/app/ble_config_codec.h"
#include "firmware/app/board_config.h"
#include "firmware/app/board_observer.h"
#include "firmware/app/board_settings.h"
#include "firmware/app/config_assembly.h"
#include "firmware/app/gateway_session.h"
#include "firmware/app/ota_agent.h"
#include "firmware/app/record_store.h"
#include "firmware/app/tag_app.h"
#include "firmware/app/tag_schedule.h"
#include "firmware/hal/ble.h"
#include "firmware/hal/clock.h"
#include "firmware/hal/flash.h"
#include "firmware/hal/io.h"
#include "firmware/hal/radio.h"
#include "firmware/hal/reset.h"
#include "firmware/hal/storage.h"
#include "firmware/hal/udp.h"

namespace uwb {

inline constexpr size_t kIdentityStorageOffset = 0;
// The legacy config records (one ConfigPush of at most 24 anchors): read at Boot() only when the
// config records below hold none (a board upgraded from before 64-anchor tables), erased by
// FACTORY_RESET, never written.
inline constexpr size_t kConfigStorageOffset = 256;
// Holds the largest ConfigPush (24 anchors, 16 bounds vertices: 1171 bytes) + the record header.
// Was 1024 before site bounds: a board upgraded from then keeps slot A (offset 256) and may lose
// the newer copy in slot B; the gateway pushes again on the Heartbeat's older revision.
inline constexpr size_t kConfigSlotBytes = 1280;
// Firmware updates (issue 14): the boot control record (boot_control.h), then the download progress
// record (ota_agent.h).
inline constexpr size_t kBootControlStorageOffset = kConfigStorageOffset + 2 * kConfigSlotBytes;
inline constexpr size_t kOtaProgressStorageOffset = kBootControlStorageOffset + 2 * kBootControlSlotBytes;
// The board's own settings (BoardSettings, board_settings.h; issue 13).
inline constexpr size_t kBoardSettingsStorageOffset = kOtaProgressStorageOffset + 2 * kOtaProgressSlotBytes;
// The config records (64-anchor tables): the config's parts (ConfigToPart, kAnchorsPerPart anchors
// each), each as u16 little-endian length + its ConfigPush encoding, in one record.
inline constexpr size_t kStoredConfigParts = (kMaxSiteAnchors + kAnchorsPerPart - 1) / kAnchorsPerPart;
inline constexpr size_t kConfigRecordsOffset = kBoardSettingsStorageOffset + 2 * kBoardSettingsSlotBytes;
inline constexpr size_t kConfigRecordSlotBytes = kRecordHeaderBytes + kStoredConfigParts * (2 + kMaxConfigPushBytes);
inline constexpr size_t kBoardStorageBytes = kConfigRecordsOffset + 2 * kConfigRecordSlotBytes;

struct BoardPlatform {
  hal::Radio* radio = nullptr;      // required
  hal::Clock* clock = nullptr;      // required
  hal::Storage* storage = nullptr;  // required, >= kBoardStorageBytes
  hal::Udp* udp = nullptr;          // null: no gateway (offline)
  hal::Io* io = nullptr;            // optional
  hal::Flash* flash = nullptr;      // optional: firmware image slots (OTA), >= 2 slots; null: no OTA
  hal::BleTransport* ble = nullptr; // optional: the BLE config service (provisioning); null: no BLE
  // optional: the record BLE provisioning commits to; null: BLE provisioning writes are refused
  BleProvisioningStore* provisioning_store = nullptr;
  hal::Reset* reset = nullptr;      // optional: the board reset (boot loader); OTA needs it and flash
};

// Factory facts of a board (eFuse / OTP / provisioning), not changed by the gateway.
inline constexpr size_t kMaxReleaseKeys = 2;  // a current and a next release key (rotation)

struct BoardProvisioning {
  uint64_t device_id = 0;
  bool is_anchor = false;
  uint16_t short_address = 0;  // 0: wait for the gateway's Welcome
  uint16_t pan = 0xDECA;
  uint16_t tx_antenna_delay_ticks = 16385;  // own delays; an anchor's config entry overrides
  uint16_t rx_antenna_delay_ticks = 16385;
  bool has_gateway = false;
  PublicKey gateway_public_key{};
  hal::UdpEndpoint gateway;
  int64_t service_interval_ns = 10'000'000;  // UDP polling period
  uint16_t hardware_revision = 1;             // Hello.hardware_revision; OTA images must match
  // Release public keys (Ed25519) trusted for firmware images (issue 14), from provisioning;
  // the first release_key_count entries are used. None: the board refuses every OtaOffer.
  std::array<ota::ReleasePublicKey, kMaxReleaseKeys> release_keys{};
  uint8_t release_key_count = 0;
  // A trial image must pass its health check within this long after booting (ota_agent.h).
  uint32_t ota_health_check_ms = 30'000;
};

struct BoardCounters {
  uint32_t boots = 0;
  uint32_t configs_applied = 0;
  uint32_t configs_refused = 0;
  uint32_t config_store_errors = 0;
  uint32_t tag_schedules_applied = 0;  // accepted (acked APPLIED; retransmissions not counted)
  uint32_t tag_schedules_refused = 0;  // STALE, INVALID or UNSUPPORTED
  uint32_t board_settings_applied = 0; // changed and persisted (retransmissions not counted)
  uint32_t board_settings_refused = 0; // STALE, INVALID or UNSUPPORTED (storage failures included)
  uint32_t board_settings_store_errors = 0;  // a stored record that did not decode at boot
};

class Board final : public hal::RadioEventSink,
                    public hal::TimerSink,
                    public SessionHandler,
                    private BleConfigTarget {
 public:
  Board(const BoardPlatform& platform, const BoardProvisioning& provisioning);
  ~Board() = default;
  Board(const Board&) = delete;
  Board& operator=(const Board&) = delete;

  // Writes `config` as the stored config (a provisioning step before Boot(), e.g. uwbsim
  // --preconfigured). The storage's error on failure.
  Status StoreConfig(const BoardConfig& config);
  // (Re)starts the firmware from storage. Errors only for a broken platform (storage, keys, a
  // flash without two image slots, a BLE stack that does not start).
  Status Boot();

  void SetObserver(BoardObserver* observer) { tag_.SetObserver(observer); }
  // A new provisioning record (the platform's console saved one): takes effect at the next
  // Boot(), as after a restart. The identity key and the stored config are kept.
  void Reprovision(const BoardProvisioning& provisioning) { prov_ = provisioning; }
  const BoardProvisioning& provisioning() const { return prov_; }

  // hal sinks
  void OnRadioEvent(hal::RadioEvent event) override;
  void OnTimer() override;

  // SessionHandler
  void OnWelcome(uint16_t short_address) override;
  Status OnConfigPush(const uwb_v1_ConfigPush& push, bool* ack) override;
  uwb_v1_CommandResult OnCommand(const uwb_v1_Command& command) override;
  Status OnTagSchedule(const uwb_v1_TagSchedule& schedule) override;
  Status OnBoardSettings(const uwb_v1_BoardSettings& settings) override;
  void FillHeartbeat(uwb_v1_Heartbeat* heartbeat) override;
  void OnOtaOffer(const uwb_v1_OtaOffer& offer) override;
  void OnOtaChunk(const uwb_v1_OtaChunk& chunk) override;

  const BoardConfig& config() const { return config_; }
  bool has_config() const { return config_.revision != 0; }
  uint16_t short_address() const { return address_; }
  const TagApp& tag() const { return tag_; }
  const AnchorResponder& anchor() const { return anchor_; }
  const AnchorCalibration& calibration() const { return calibration_; }
  const GatewaySession& session() const { return session_; }
  const OtaAgent& ota() const { return ota_; }
  // The trial health check's inputs now (ota_agent.h).
  OtaHealth Health() const;
  const BoardCounters& counters() const { return counters_; }
  // The board settings it runs (sequence 0: none; the provisioned delays).
  const BoardSettingsState& board_settings() const { return settings_; }
  bool ranging_enabled() const { return ranging_enabled_; }
  // The image slot running now (platform flash), -1 without flash.
  int image_slot() const { return hw_.flash != nullptr ? hw_.flash->RunningSlot() : -1; }

 private:
  void ApplyConfig(const BoardConfig& config);
  void ApplyOwnDelays();  // the radio's and the tag's delays from settings_ (between rounds)
  // Applies what was accepted while a round ran (config, then tag schedule); true if anything was.
  bool ApplyPendingBetweenRounds();
  void StartRole();
  void ScheduleNextRound(int64_t now_ns);
  void HandleCalibrationTimer(int64_t now_ns);
  void EndCalibrationSlot(int64_t now_ns);
  void HandleRangingTimeout(int64_t now_ns);
  void SetRangingTimeout(uint32_t timeout_us, int64_t now_ns);
  void ArmTimer();
  uint16_t OwnTxDelay() const;
  uint16_t OwnRxDelay() const;
  Status CheckFlash() const;
  Status LoadConfig(BoardConfig* out);  // the stored config (config records, else legacy ones)
  // BleConfigTarget (the BLE config service)
  BleAnchorTable ReadAnchors() override;
  Status WriteAnchors(const BleAnchorTable& table) override;
  BleGatewayInfo ReadGateway() override;
  BleProvisioningState ReadProvisioning() override;
  Status CommitProvisioning(const BleProvisioningEdit& edit) override;

  BoardPlatform hw_;
  BoardProvisioning prov_;
  RecordStore config_store_;         // the config records
  RecordStore legacy_config_store_;  // read when config_store_ holds none
  RecordStore settings_store_;
  BoardSettingsState settings_;
  bool settings_pending_ = false;  // accepted while a round ran: not on the radio yet
  GatewaySession session_;
  OtaAgent ota_;
  std::array<char, 24> firmware_version_{};  // of the running image
  bool config_acked_ = false;    // a ConfigPush acked APPLIED since this boot
  uint32_t polls_at_boot_ = 0;   // anchor: AnchorCounters::polls_answered at Boot()
  uint32_t ranged_at_boot_ = 0;  // tag: TagApp::rounds_with_ranges() at Boot()
  int64_t ota_deadline_ns_ = INT64_MAX;
  bool platform_reset_ = false;  // the pending reboot is a platform reset (OTA_APPLY)
  TagApp tag_;
  AnchorResponder anchor_;
  AnchorCalibration calibration_;
  BleConfigService ble_service_{this};
  BoardConfig config_;
  BoardConfig pending_;
  bool has_pending_ = false;
  TagScheduleConfig tag_schedule_;  // the newest accepted TagSchedule (of the newest config)
  bool has_tag_schedule_ = false;
  bool tag_schedule_pending_ = false;  // accepted while a round ran: not in the tag app yet
  bool ranging_enabled_ = true;
  bool role_started_ = false;
  uint16_t address_ = 0;
  static constexpr int64_t kNever = INT64_MAX;
  int64_t ranging_deadline_ns_ = kNever;
  bool round_pending_start_ = false;  // ranging deadline = start of the next round
  int64_t service_deadline_ns_ = kNever;
  int64_t identify_end_ns_ = kNever;
  int64_t reboot_at_ns_ = kNever;
  bool factory_reset_ = false;
  std::array<uint8_t, kConfigRecordSlotBytes> record_buf_{};
  uwb_v1_ConfigPush push_buf_ = uwb_v1_ConfigPush_init_zero;
  ConfigAssembly assembly_;  // ConfigPush parts of the revision in transit (and of the stored record at Boot())
  BoardCounters counters_;
};

}  // namespace uwb
