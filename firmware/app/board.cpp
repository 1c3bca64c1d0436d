#include "firmware/app/board.h"

#include <cstring>

#include "firmware/app/npb_enum.h"
#include "firmware/app/tdma.h"

namespace uwb {

static_assert(kMaxConfigPushBytes + kRecordHeaderBytes <= kConfigSlotBytes,
              "a legacy config slot holds the largest single ConfigPush");
static_assert(kStoredConfigParts <= kMaxConfigParts);

Board::Board(const BoardPlatform& platform, const BoardProvisioning& provisioning)
    : hw_(platform),
      prov_(provisioning),
      config_store_(platform.storage, kConfigRecordsOffset, kConfigRecordSlotBytes),
      legacy_config_store_(platform.storage, kConfigStorageOffset, kConfigSlotBytes),
      settings_store_(platform.storage, kBoardSettingsStorageOffset, kBoardSettingsSlotBytes),
      session_(platform.udp, platform.storage, kIdentityStorageOffset),
      ota_(platform.flash, platform.storage, kBootControlStorageOffset, kOtaProgressStorageOffset),
      tag_(platform.radio, &session_),
      anchor_(platform.radio),
      calibration_(platform.radio, &session_) {}

Status Board::StoreConfig(const BoardConfig& config) {
  size_t at = 0;
  for (size_t p = 0; p < ConfigPartCount(config); ++p) {
    ConfigToPart(config, p, &push_buf_);
    if (at + 2 > record_buf_.size()) return Status(StatusCode::kResourceExhausted, "config record: too large");
    const Result<size_t> n = EncodeConfigPush(push_buf_, std::span<uint8_t>(record_buf_).subspan(at + 2));
    if (!n.ok()) return n.status();
    record_buf_[at] = static_cast<uint8_t>(n.value());
    record_buf_[at + 1] = static_cast<uint8_t>(n.value() >> 8);
    at += 2 + n.value();
  }
  return config_store_.Save(std::span<const uint8_t>(record_buf_.data(), at));
}

Status Board::LoadConfig(BoardConfig* out) {
  const Status corrupt(StatusCode::kDataLoss, "config record: does not decode");
  Result<size_t> n = config_store_.Load(record_buf_);
  if (!n.ok() && n.status().code() == StatusCode::kNotFound) {
    n = legacy_config_store_.Load(record_buf_);  // upgraded from single-part records
    if (!n.ok()) return n.status();
    if (!DecodeConfigPush(std::span<const uint8_t>(record_buf_.data(), n.value()), &push_buf_).ok()) return corrupt;
    return ConfigFromPush(push_buf_, BoardConfig{}, out);
  }
  if (!n.ok()) return n.status();
  assembly_.Reset();
  bool complete = false;
  for (size_t at = 0; at < n.value() && !complete;) {
    if (at + 2 > n.value()) return corrupt;
    const size_t len = size_t{record_buf_[at]} | size_t{record_buf_[at + 1]} << 8;
    if (at + 2 + len > n.value()) return corrupt;
    if (!DecodeConfigPush(std::span<const uint8_t>(record_buf_.data() + at + 2, len), &push_buf_).ok()) return corrupt;
    if (const Status v = assembly_.Add(push_buf_, &complete); !v.ok()) return v;
    at += 2 + len;
  }
  if (!complete) return corrupt;
  const Status v = ConfigFromParts(assembly_.head(), assembly_.anchors(), BoardConfig{}, out);
  assembly_.Reset();
  return v;
}

Status Board::Boot() {
  ++counters_.boots;
  if (const Status s = CheckFlash(); !s.ok()) return s;  // 1. image slots
  hw_.radio->Idle();
  hw_.radio->SetEventSink(this);
  hw_.clock->SetTimerSink(this);
  hw_.clock->CancelTimer();
  ranging_deadline_ns_ = service_deadline_ns_ = identify_end_ns_ = reboot_at_ns_ = kNever;
  ota_deadline_ns_ = kNever;
  platform_reset_ = false;
  config_acked_ = false;
  polls_at_boot_ = anchor_.counters().polls_answered;
  ranged_at_boot_ = tag_.rounds_with_ranges();
  // The running image's version (its header; the factory version without one).
  ota::FirmwareVersion factory;
  if (const Result<ota::FirmwareVersion> f = ota::ParseVersion(kFirmwareVersion, std::strlen(kFirmwareVersion)); f.ok()) {
    factory = f.value();
  }
  const ota::FirmwareVersion running =
      hw_.flash != nullptr ? SlotVersion(*hw_.flash, hw_.flash->RunningSlot(), factory) : factory;
  if (!ota::FormatVersion(running, firmware_version_).ok()) firmware_version_[0] = '\0';
  round_pending_start_ = false;
  has_pending_ = false;
  has_tag_schedule_ = tag_schedule_pending_ = false;  // RAM only: a boot runs the stored config's
  ranging_enabled_ = true;
  role_started_ = false;
  tag_.ranging().Abort();
  tag_.ClearTagSchedule();
  calibration_.Abort();
  anchor_.Stop();
  if (hw_.io != nullptr && hw_.io->LedCount() > 0) hw_.io->SetLed(0, false);

  // 2. Last good config.
  config_ = BoardConfig{};
  assembly_.Reset();
  {
    BoardConfig loaded;
    const Status v = LoadConfig(&loaded);
    if (v.ok()) {
      config_ = loaded;
    } else if (v.code() != StatusCode::kNotFound) {
      ++counters_.config_store_errors;
    }
  }
  // The board's own settings (none stored: the provisioned delays).
  settings_ = BoardSettingsState{};
  settings_pending_ = false;
  {
    std::array<uint8_t, kBoardSettingsSlotBytes> rec{};
    const Result<size_t> s = settings_store_.Load(rec);
    if (s.ok()) {
      BoardSettingsState loaded;
      if (DecodeBoardSettings(std::span<const uint8_t>(rec.data(), s.value()), &loaded).ok()) {
        settings_ = loaded;
      } else {
        ++counters_.board_settings_store_errors;
      }
    }
  }
  // 3. Gateway session.
  const int64_t now = hw_.clock->NowNs();
  if (prov_.has_gateway && hw_.udp != nullptr) {
    if (const Status g = hw_.udp->SetGateway(prov_.gateway); !g.ok()) return g;  // e.g. port 0
    SessionSettings ss;
    ss.device_id = prov_.device_id;
    ss.hardware_revision = prov_.hardware_revision;
    ss.role = prov_.is_anchor ? uwb_v1_Role_ROLE_ANCHOR : uwb_v1_Role_ROLE_TAG;
    ss.capabilities = uwb_v1_Capability_CAPABILITY_SS_TWR | uwb_v1_Capability_CAPABILITY_DS_TWR |
                      uwb_v1_Capability_CAPABILITY_ONE_TO_MANY_DS_TWR |
                      uwb_v1_Capability_CAPABILITY_CHANNEL_9 |
                      (prov_.is_anchor ? 0u : uint32_t{uwb_v1_Capability_CAPABILITY_ONBOARD_FILTER}) |
                      (hw_.flash != nullptr && hw_.reset != nullptr ? uint32_t{uwb_v1_Capability_CAPABILITY_OTA} : 0u);
    ss.firmware_version = firmware_version_.data();
    ss.gateway_public_key = prov_.gateway_public_key;
    const Status s = session_.Start(ss, this, now);
    if (!s.ok()) return s;
    service_deadline_ns_ = now;
  } else if (hw_.storage != nullptr) {
    // Not provisioned with a gateway (factory-new): the identity key is still made at first boot,
    // so the console can show its fingerprint before the board is provisioned.
    if (const Status s = session_.LoadIdentity(); !s.ok()) return s;
  }
  OtaAgentSettings os;
  os.hardware_revision = prov_.hardware_revision;
  os.release_keys = prov_.release_keys.data();
  os.release_key_count = prov_.release_key_count <= kMaxReleaseKeys ? prov_.release_key_count : kMaxReleaseKeys;
  os.health_check_ns = int64_t{prov_.ota_health_check_ms} * 1'000'000;
  os.factory_version = factory;
  ota_.Start(os, &session_, now);
  if (ota_.state() == uwb_v1_OtaState_OTA_STATE_TRIAL) ota_deadline_ns_ = now;
  address_ = prov_.short_address;
  if (session_.started() && session_.enrolled()) address_ = session_.short_address();
  // 4. Radio and role.
  StartRole();
  ArmTimer();
  // 5. The BLE config service.
  if (hw_.ble != nullptr) {
    hw_.ble->Stop();
    if (const Status s = hw_.ble->Start(&ble_service_); !s.ok()) return s;
  }
  return Status::Ok();
}

Status Board::CheckFlash() const {
  if (hw_.flash == nullptr) return Status::Ok();
  if (hw_.flash->SlotCount() < 2) {
    return Status(StatusCode::kFailedPrecondition, "platform flash: fewer than 2 image slots");
  }
  if (hw_.flash->SlotSize() == 0) return Status(StatusCode::kFailedPrecondition, "platform flash: empty image slots");
  const int running = hw_.flash->RunningSlot();
  if (running < 0 || running >= hw_.flash->SlotCount()) {
    return Status(StatusCode::kFailedPrecondition, "platform flash: running slot out of range");
  }
  return Status::Ok();
}

BleAnchorTable Board::ReadAnchors() {
  BleAnchorTable t;
  t.count = uint8_t(config_.anchor_count < kMaxBleAnchors ? config_.anchor_count : kMaxBleAnchors);
  for (size_t i = 0; i < t.count; ++i) {
    t.anchors[i] = config_.anchors[i];
    t.anchors[i].range_bias_m = 0;  // not carried over BLE
  }
  return t;
}

BleGatewayInfo Board::ReadGateway() {
  BleGatewayInfo g;
  if (!prov_.has_gateway) return g;  // all zero: none provisioned
  g.endpoint = prov_.gateway;
  g.public_key = prov_.gateway_public_key;
  return g;
}

Status Board::WriteAnchors(const BleAnchorTable&) {
  return Status(StatusCode::kFailedPrecondition, "BLE config writes are not supported yet (config comes from the gateway)");
}

BleProvisioningState Board::ReadProvisioning() {
  BleProvisioningState st;
  if (hw_.provisioning_store != nullptr) st.wifi = hw_.provisioning_store->ReadWifi();
  st.release_keys.count = prov_.release_key_count;
  for (size_t i = 0; i < prov_.release_key_count && i < kBleMaxReleaseKeys; ++i) {
    st.release_keys.keys[i] = prov_.release_keys[i];
  }
  st.identity.device_id = prov_.device_id;
  st.identity.hardware_revision = prov_.hardware_revision;
  st.identity.has_key = session_.has_identity();
  if (st.identity.has_key) st.identity.key = session_.public_key();
  // Open while factory-new (no gateway key pinned yet) and there is a record to commit to.
  bool pinned = false;
  for (uint8_t b : prov_.gateway_public_key) pinned = pinned || b != 0;
  st.identity.window_open = !pinned && hw_.provisioning_store != nullptr;
  return st;
}

Status Board::CommitProvisioning(const BleProvisioningEdit& edit) {
  if (hw_.provisioning_store == nullptr) {
    return Status(StatusCode::kFailedPrecondition, "this platform keeps no provisioning record for BLE");
  }
  return hw_.provisioning_store->Commit(edit);
}

uint16_t Board::OwnTxDelay() const {
  if (prov_.is_anchor) {
    const int i = config_.FindAnchor(address_);
    if (i >= 0) return config_.anchors[size_t(i)].antenna_delay_ticks;
  } else if (settings_.sequence != 0) {
    return settings_.antenna_delay_ticks;
  }
  return prov_.tx_antenna_delay_ticks;
}

uint16_t Board::OwnRxDelay() const {
  if (prov_.is_anchor) {
    const int i = config_.FindAnchor(address_);
    if (i >= 0) return config_.anchors[size_t(i)].antenna_delay_ticks;
  } else if (settings_.sequence != 0) {
    return settings_.antenna_delay_ticks;
  }
  return prov_.rx_antenna_delay_ticks;
}

void Board::ApplyOwnDelays() {
  settings_pending_ = false;
  if (!role_started_) return;  // StartRole() applies them
  hw_.radio->SetAntennaDelays(OwnTxDelay(), OwnRxDelay());
  tag_.Configure(config_, address_, prov_.pan, OwnTxDelay());
}

Status Board::OnBoardSettings(const uwb_v1_BoardSettings& in) {
  BoardSettingsState next = settings_;
  bool changed = false;
  const Status v = CheckBoardSettings(in, settings_, prov_.is_anchor, &next, &changed);
  if (!v.ok()) {
    ++counters_.board_settings_refused;
    return v;
  }
  if (!changed) return Status::Ok();  // a retransmission: acked again
  std::array<uint8_t, kBoardSettingsRecordBytes> rec{};
  const Result<size_t> n = EncodeBoardSettings(next, rec);
  if (!n.ok() || !settings_store_.Save(std::span<const uint8_t>(rec.data(), n.value())).ok()) {
    ++counters_.board_settings_refused;
    return Status(StatusCode::kUnavailable, "storage: the settings could not be saved");  // UNSUPPORTED
  }
  settings_ = next;
  ++counters_.board_settings_applied;
  if (tag_.ranging().busy()) {
    settings_pending_ = true;  // after the round in flight
    return Status::Ok();
  }
  ApplyOwnDelays();
  return Status::Ok();
}

void Board::StartRole() {
  role_started_ = false;
  ranging_deadline_ns_ = kNever;
  round_pending_start_ = false;
  if (address_ == 0 || address_ == kBroadcastAddress) return;  // wait for Welcome
  if (!hw_.radio->Configure(config_.phy).ok()) return;
  hw_.radio->SetAntennaDelays(OwnTxDelay(), OwnRxDelay());
  if (prov_.is_anchor) {
    calibration_.Abort();  // a config applied mid-slot ends the slot (its ranges are not reported)
    anchor_.Start(AnchorResponder::Settings{address_, prov_.pan, OwnTxDelay()});
    calibration_.Configure(config_, address_, prov_.pan, OwnTxDelay());
    role_started_ = true;
    ScheduleNextRound(hw_.clock->NowNs());
    return;
  }
  tag_.Configure(config_, address_, prov_.pan, OwnTxDelay());
  role_started_ = true;
  ScheduleNextRound(hw_.clock->NowNs());
}

void Board::ApplyConfig(const BoardConfig& config) {
  config_ = config;
  ++counters_.configs_applied;
  if (prov_.is_anchor) {
    // The anchor's own antenna delay may have changed: restart listening (no exchange is cut
    // short that the tag would not survive).
    StartRole();
    return;
  }
  if (!hw_.radio->Configure(config_.phy).ok()) return;
  hw_.radio->SetAntennaDelays(OwnTxDelay(), OwnRxDelay());
  tag_.Configure(config_, address_, prov_.pan, OwnTxDelay());  // drops another revision's schedule
  if (has_tag_schedule_ && tag_schedule_.config_revision == config_.revision) {
    tag_.SetTagSchedule(tag_schedule_);
  } else {
    has_tag_schedule_ = false;
  }
  tag_schedule_pending_ = false;
  if (!role_started_) StartRole();
}

bool Board::ApplyPendingBetweenRounds() {
  bool applied = false;
  if (has_pending_) {
    has_pending_ = false;
    ApplyConfig(pending_);  // with a tag schedule accepted for it
    applied = true;
  }
  if (settings_pending_) {
    ApplyOwnDelays();
    applied = true;
  }
  if (tag_schedule_pending_) {
    tag_schedule_pending_ = false;
    if (has_tag_schedule_ && tag_schedule_.config_revision == config_.revision) {
      tag_.SetTagSchedule(tag_schedule_);
    }
    applied = true;
  }
  return applied;
}

void Board::ScheduleNextRound(int64_t now_ns) {
  if (!role_started_) return;
  if (prov_.is_anchor) {
    const int64_t next = calibration_.NextSlotNs(now_ns + 1);
    ranging_deadline_ns_ = next == INT64_MAX ? kNever : next;
    round_pending_start_ = next != INT64_MAX;
    return;
  }
  if (!ranging_enabled_ || config_.anchor_count == 0) {
    ranging_deadline_ns_ = kNever;
    round_pending_start_ = false;
    return;
  }
  ranging_deadline_ns_ = tag_.NextRoundNs(now_ns + 1);
  round_pending_start_ = true;
}

void Board::SetRangingTimeout(uint32_t timeout_us, int64_t now_ns) {
  round_pending_start_ = false;
  ranging_deadline_ns_ = timeout_us == kNoTimeout ? kNever : now_ns + int64_t{timeout_us} * 1000;
}

void Board::OnRadioEvent(hal::RadioEvent event) {
  const int64_t now = hw_.clock->NowNs();
  if (prov_.is_anchor) {
    if (!calibration_.busy()) {
      anchor_.OnEvent(event);
      return;
    }
    const uint32_t t = calibration_.OnEvent(event, now);
    if (calibration_.busy()) {
      SetRangingTimeout(t, now);
    } else {
      EndCalibrationSlot(now);
    }
    ArmTimer();
    return;
  }
  if (!tag_.ranging().busy()) return;
  const uint32_t t = tag_.OnEvent(event, now);
  if (tag_.ranging().busy()) {
    SetRangingTimeout(t, now);
  } else {
    ApplyPendingBetweenRounds();
    ScheduleNextRound(now);
  }
  ArmTimer();
}

void Board::EndCalibrationSlot(int64_t now_ns) {
  anchor_.Resume();
  ScheduleNextRound(now_ns);
}

void Board::HandleCalibrationTimer(int64_t now_ns) {
  if (round_pending_start_) {
    round_pending_start_ = false;
    anchor_.Stop();  // the radio is the initiator's for the slot
    const uint32_t t = calibration_.StartSlot(now_ns);
    if (calibration_.busy()) {
      SetRangingTimeout(t, now_ns);
    } else {
      EndCalibrationSlot(now_ns);
    }
    return;
  }
  if (!calibration_.busy()) {
    ScheduleNextRound(now_ns);
    return;
  }
  const uint32_t t = calibration_.OnEvent(hal::RadioEvent::kTimeout, now_ns);
  if (calibration_.busy()) {
    SetRangingTimeout(t, now_ns);
  } else {
    EndCalibrationSlot(now_ns);
  }
}

void Board::HandleRangingTimeout(int64_t now_ns) {
  if (prov_.is_anchor) return HandleCalibrationTimer(now_ns);
  if (round_pending_start_) {
    // Between rounds: where a new config or tag schedule takes effect. Its slot may be another.
    if (ApplyPendingBetweenRounds() && !InsideOwnSlot(tag_.schedule(), now_ns, 0)) {
      ScheduleNextRound(now_ns);
      return;
    }
    if (!ranging_enabled_ || config_.anchor_count == 0) {
      ScheduleNextRound(now_ns);
      return;
    }
    const uint32_t t = tag_.StartRound(now_ns);
    if (tag_.ranging().busy()) {
      SetRangingTimeout(t, now_ns);
    } else {
      ScheduleNextRound(now_ns);
    }
    return;
  }
  if (!tag_.ranging().busy()) {
    ScheduleNextRound(now_ns);
    return;
  }
  const uint32_t t = tag_.OnEvent(hal::RadioEvent::kTimeout, now_ns);
  if (tag_.ranging().busy()) {
    SetRangingTimeout(t, now_ns);
  } else {
    ApplyPendingBetweenRounds();
    ScheduleNextRound(now_ns);
  }
}

void Board::OnTimer() {
  const int64_t now = hw_.clock->NowNs();
  if (reboot_at_ns_ <= now) {
    reboot_at_ns_ = kNever;
    if (platform_reset_ && hw_.reset != nullptr) {
      platform_reset_ = false;
      hw_.clock->CancelTimer();
      hw_.reset->RequestReset();  // the boot loader starts the trial image
      return;
    }
    if (factory_reset_) {
      factory_reset_ = false;
      // Ignored: a factory reset is best effort; what could not be erased is still checked (and
      // refused when invalid) by the Boot() below.
      session_.EraseIdentity().IgnoreError();
      const std::array<uint8_t, 1> bad{0};
      config_store_.Save(bad).IgnoreError();
      config_store_.Save(bad).IgnoreError();
      legacy_config_store_.Save(bad).IgnoreError();
      legacy_config_store_.Save(bad).IgnoreError();
      settings_store_.Save(bad).IgnoreError();
      settings_store_.Save(bad).IgnoreError();
    }
    // Ignored: Boot() fails only for provisioning the first Boot() accepted; nothing to report to.
    Boot().IgnoreError();
    return;
  }
  if (ranging_deadline_ns_ <= now) {
    ranging_deadline_ns_ = kNever;
    HandleRangingTimeout(now);
  }
  if (identify_end_ns_ <= now) {
    identify_end_ns_ = kNever;
    if (hw_.io != nullptr) hw_.io->SetLed(0, false);
  }
  if (service_deadline_ns_ <= now) {
    const int64_t next = session_.Service(now);
    const int64_t poll = now + prov_.service_interval_ns;
    service_deadline_ns_ = next < poll ? next : poll;
  }
  if (ota_deadline_ns_ <= now || service_deadline_ns_ != kNever) {
    // After the session: the offers, chunks and commands it dispatched are in the agent now.
    ota_deadline_ns_ = ota_.Service(now, Health());
    if (ota_.reset_requested() && hw_.reset != nullptr) {
      hw_.clock->CancelTimer();
      hw_.reset->RequestReset();  // the boot loader boots the previous image
      return;
    }
  }
  ArmTimer();
}

OtaHealth Board::Health() const {
  OtaHealth h;
  h.session_up = session_.welcomed();
  h.config_acked = config_acked_;
  h.ranged = prov_.is_anchor ? anchor_.counters().polls_answered > polls_at_boot_
                             : tag_.rounds_with_ranges() > ranged_at_boot_;
  return h;
}

void Board::OnOtaOffer(const uwb_v1_OtaOffer& offer) { ota_.OnOffer(offer, hw_.clock->NowNs()); }

void Board::OnOtaChunk(const uwb_v1_OtaChunk& chunk) { ota_.OnChunk(chunk, hw_.clock->NowNs()); }

void Board::ArmTimer() {
  int64_t d = ranging_deadline_ns_;
  if (service_deadline_ns_ < d) d = service_deadline_ns_;
  if (identify_end_ns_ < d) d = identify_end_ns_;
  if (reboot_at_ns_ < d) d = reboot_at_ns_;
  if (ota_deadline_ns_ < d) d = ota_deadline_ns_;
  if (d == kNever) {
    hw_.clock->CancelTimer();
  } else {
    hw_.clock->SetTimer(d);
  }
}

void Board::OnWelcome(uint16_t short_address) {
  ota_.OnWelcome();  // a gateway that restarted learns the OTA state (before the first window)
  if (short_address == address_ && role_started_) return;
  address_ = short_address;
  if (!tag_.ranging().busy()) StartRole();  // an anchor's calibration slot is aborted
}

Status Board::OnConfigPush(const uwb_v1_ConfigPush& push, bool* ack) {
  *ack = true;
  const BoardConfig& newest = has_pending_ ? pending_ : config_;
  if (push.revision != 0 && push.revision < newest.revision) {
    ++counters_.configs_refused;
    return Status(StatusCode::kFailedPrecondition, "revision: older than applied");  // STALE
  }
  if (push.revision != 0 && push.revision == newest.revision) {
    config_acked_ = true;
    return Status::Ok();  // retransmission
  }
  bool complete = false;
  if (const Status a = assembly_.Add(push, &complete); !a.ok()) {
    ++counters_.configs_refused;
    return a;
  }
  if (!complete) {
    *ack = false;  // the revision's other parts are missing (or the part is of an older one)
    return Status::Ok();
  }
  BoardConfig next;
  const Status v = ConfigFromParts(assembly_.head(), assembly_.anchors(), BoardConfig{}, &next);
  assembly_.Reset();  // a retransmission of a refused revision is assembled and answered again
  if (!v.ok()) {
    ++counters_.configs_refused;
    return v;
  }
  if (!StoreConfig(next).ok()) {
    ++counters_.config_store_errors;
    return Status(StatusCode::kUnavailable, "storage: write failed");  // UNSUPPORTED
  }
  has_tag_schedule_ = tag_schedule_pending_ = false;  // a new revision drops the tag schedule
  if (prov_.is_anchor || !tag_.ranging().busy()) {
    ApplyConfig(next);
    if (!prov_.is_anchor) ScheduleNextRound(hw_.clock->NowNs());
  } else {
    pending_ = next;
    has_pending_ = true;
  }
  config_acked_ = true;
  return Status::Ok();
}

Status Board::OnTagSchedule(const uwb_v1_TagSchedule& in) {
  if (prov_.is_anchor) {
    ++counters_.tag_schedules_refused;
    return Status(StatusCode::kUnavailable, "role: an anchor has no tag schedule");  // UNSUPPORTED
  }
  const BoardConfig& newest = has_pending_ ? pending_ : config_;
  const bool same_revision = has_tag_schedule_ && tag_schedule_.config_revision == in.config_revision &&
                             in.config_revision == newest.revision;
  if (same_revision && in.sequence < tag_schedule_.sequence) {
    ++counters_.tag_schedules_refused;
    return Status(StatusCode::kFailedPrecondition, "sequence: older than the applied one");  // STALE
  }
  TagScheduleConfig next;
  if (const Status v = TagScheduleFromProto(in, newest, tag_.ranging().settings().timing, &next); !v.ok()) {
    ++counters_.tag_schedules_refused;
    return v;
  }
  if (same_revision && in.sequence == tag_schedule_.sequence) {
    if (next == tag_schedule_) return Status::Ok();  // a retransmission: acked again, not re-applied
    ++counters_.tag_schedules_refused;
    return Status(StatusCode::kFailedPrecondition, "sequence: reused for another schedule");  // STALE
  }
  tag_schedule_ = next;
  has_tag_schedule_ = true;
  ++counters_.tag_schedules_applied;
  if (tag_.ranging().busy()) {
    tag_schedule_pending_ = true;  // after the round in flight (with the pending config, if any)
    return Status::Ok();
  }
  tag_.SetTagSchedule(tag_schedule_);
  ScheduleNextRound(hw_.clock->NowNs());
  return Status::Ok();
}

uwb_v1_CommandResult Board::OnCommand(const uwb_v1_Command& command) {
  const int64_t now = hw_.clock->NowNs();
  switch (NpbEnumValue(command.type)) {
    case uwb_v1_CommandType_COMMAND_TYPE_REBOOT:
      reboot_at_ns_ = now + int64_t{command.duration_ms} * 1'000'000 + 1;
      return uwb_v1_CommandResult_COMMAND_RESULT_DONE;
    case uwb_v1_CommandType_COMMAND_TYPE_IDENTIFY:
      if (hw_.io == nullptr || hw_.io->LedCount() == 0) {
        return uwb_v1_CommandResult_COMMAND_RESULT_UNSUPPORTED;
      }
      hw_.io->SetLed(0, true);
      identify_end_ns_ = now + int64_t{command.duration_ms == 0 ? 5000u : command.duration_ms} * 1'000'000;
      return uwb_v1_CommandResult_COMMAND_RESULT_DONE;
    case uwb_v1_CommandType_COMMAND_TYPE_START_RANGING:
      ranging_enabled_ = true;
      if (!tag_.ranging().busy()) ScheduleNextRound(now);
      return uwb_v1_CommandResult_COMMAND_RESULT_DONE;
    case uwb_v1_CommandType_COMMAND_TYPE_STOP_RANGING:
      ranging_enabled_ = false;
      return uwb_v1_CommandResult_COMMAND_RESULT_DONE;
    case uwb_v1_CommandType_COMMAND_TYPE_SEND_HEARTBEAT:
      return uwb_v1_CommandResult_COMMAND_RESULT_DONE;  // the session sends it after the ack
    case uwb_v1_CommandType_COMMAND_TYPE_OTA_APPLY: {
      if (hw_.flash == nullptr || hw_.reset == nullptr) return uwb_v1_CommandResult_COMMAND_RESULT_UNSUPPORTED;
      const uwb_v1_CommandResult r = ota_.Apply();
      if (r == uwb_v1_CommandResult_COMMAND_RESULT_DONE) {
        reboot_at_ns_ = now + int64_t{command.duration_ms} * 1'000'000 + 1;
        platform_reset_ = true;
      }
      return r;
    }
    case uwb_v1_CommandType_COMMAND_TYPE_OTA_ABORT:
      if (hw_.flash == nullptr) return uwb_v1_CommandResult_COMMAND_RESULT_UNSUPPORTED;
      if (platform_reset_) {  // an OTA_APPLY not carried out yet
        platform_reset_ = false;
        reboot_at_ns_ = kNever;
      }
      return ota_.Abort();  // a trial rolled back: the reset follows in OnTimer
    case uwb_v1_CommandType_COMMAND_TYPE_FACTORY_RESET:
      factory_reset_ = true;
      reboot_at_ns_ = now + 1;
      return uwb_v1_CommandResult_COMMAND_RESULT_DONE;
    default:
      return uwb_v1_CommandResult_COMMAND_RESULT_UNSUPPORTED;
  }
}

void Board::FillHeartbeat(uwb_v1_Heartbeat* hb) {
  hb->uptime_ms = uint64_t(hw_.clock->NowNs() / 1'000'000);
  hb->config_revision = config_.revision;
  if (prov_.is_anchor) {
    const AnchorCounters& c = anchor_.counters();
    hb->tx_frames = c.tx_frames;
    hb->rx_frames = c.rx_frames;
    hb->rx_errors = c.rx_errors + c.bad_frames;
  } else {
    const TagRangingCounters& c = tag_.ranging().counters();
    hb->rounds = c.rounds;
    hb->rx_errors = c.rx_errors + c.bad_frames;
    hb->rx_timeouts = c.timeouts;
  }
}

}  // namespace uwb
