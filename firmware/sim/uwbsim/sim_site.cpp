#include "firmware/sim/uwbsim/sim_site.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "firmware/sim/dw3000_model/dw3000_sim_board.h"

namespace uwb::sim {
namespace {

uint16_t Round16(double ticks) {
  const long v = std::lround(ticks);
  return static_cast<uint16_t>(std::clamp<long>(v, 0, 0xFFFF));
}

}  // namespace

uint16_t ConfiguredAnchorDelay(Board& b, bool calibrated) {
  if (!calibrated) return kNominalAntennaDelayTicks;
  return Round16(0.5 * (b.radio.params().true_tx_antenna_delay_ticks +
                        b.radio.params().true_rx_antenna_delay_ticks));
}

BoardConfig ScenarioConfig(World& world, bool calibrated, uint32_t tag_slot,
                           uint32_t min_slot_length_us, std::optional<double> tag_height_m) {
  const Scenario& sc = world.scenario();
  BoardConfig c;
  c.revision = 1;
  for (size_t i = 0; i < world.board_count() && c.anchor_count < kMaxSiteAnchors; ++i) {
    Board& b = world.board(i);
    if (b.role != BoardRole::kAnchor) continue;
    AnchorEntry& e = c.anchors[c.anchor_count++];
    e.id = static_cast<uint16_t>(b.id());
    e.x_m = float(b.configured_position.x());
    e.y_m = float(b.configured_position.y());
    e.z_m = float(b.configured_position.z());
    e.antenna_delay_ticks = ConfiguredAnchorDelay(b, calibrated);
  }
  switch (sc.ranging.method) {
    case RangingMethod::kOneToMany: c.method = uwb::RangingMethod::kOneToManyDsTwr; break;
    case RangingMethod::kDsTwr: c.method = uwb::RangingMethod::kDsTwr; break;
    case RangingMethod::kSsTwr: c.method = uwb::RangingMethod::kSsTwr; break;
  }
  const uint32_t tags = std::max<uint32_t>(1, uint32_t(sc.tags.size()));
  const double rate = sc.ranging.rate_hz > 0 ? sc.ranging.rate_hz : 10.0;
  uint32_t period = uint32_t(std::lround(1e6 / rate));
  uint32_t slot = period / tags;
  if (slot < min_slot_length_us) {  // too many tags for the rate: stretch the superframe
    slot = min_slot_length_us;
    period = slot * tags;
  }
  c.schedule.superframe_period_us = period;
  c.schedule.slot_count = tags;
  c.schedule.slot_index = tag_slot % tags;
  c.schedule.slot_length_us = slot;
  c.schedule.report_rate_hz = 0;
  c.phy = sc.phy;
  // Anchors (nearly) in one plane cannot resolve z: configure the 2D filter at the tag's height,
  // as an installer would for such a site.
  double zmin = 1e9, zmax = -1e9;
  for (size_t i = 0; i < c.anchor_count; ++i) {
    zmin = std::min(zmin, double(c.anchors[i].z_m));
    zmax = std::max(zmax, double(c.anchors[i].z_m));
  }
  if (c.anchor_count > 0 && zmax - zmin < 1.0 && tag_height_m) {
    c.filter.mode = FilterMode::kFixedHeight;
    c.filter.fixed_height_m = Scalar(*tag_height_m);
  }
  return c;
}

BoardProvisioning FactoryNewProvisioning(Board& b) {
  BoardProvisioning p;
  p.device_id = kDeviceIdBase | b.id();
  return p;
}

bool IsFactoryNew(const SiteOptions& o, uint32_t board_id) {
  return std::find(o.factory_new.begin(), o.factory_new.end(), board_id) != o.factory_new.end();
}

BoardProvisioning ScenarioProvisioning(Board& b, const SiteOptions& o) {
  if (IsFactoryNew(o, b.id())) return FactoryNewProvisioning(b);
  BoardProvisioning p;
  p.device_id = kDeviceIdBase | b.id();
  p.is_anchor = b.role == BoardRole::kAnchor;
  p.short_address = o.preconfigured ? static_cast<uint16_t>(b.id()) : 0;
  if (o.calibrated_antenna_delays) {
    p.tx_antenna_delay_ticks = Round16(b.radio.params().true_tx_antenna_delay_ticks);
    p.rx_antenna_delay_ticks = Round16(b.radio.params().true_rx_antenna_delay_ticks);
  }
  p.has_gateway = o.gateway;
  p.gateway_public_key = o.gateway_public_key;
  p.gateway.ipv4[0] = 127;
  p.gateway.ipv4[3] = 1;
  p.gateway.port = 7710;  // the SimUdp hook decides where datagrams really go
  p.hardware_revision = o.hardware_revision;
  p.release_key_count = 0;
  for (const ota::ReleasePublicKey& k : o.release_keys) {
    if (p.release_key_count == kMaxReleaseKeys) break;
    p.release_keys[p.release_key_count++] = k;
  }
  p.ota_health_check_ms = o.ota_health_check_ms;
  return p;
}

class SimSite::BoardReset final : public hal::Reset {
 public:
  BoardReset(SimSite* site, size_t index) : site_(site), index_(index) {}
  void RequestReset() override { site_->ScheduleReset(index_); }

 private:
  SimSite* site_;
  size_t index_;
};

SimSite::SimSite(const Scenario& scenario, const SiteOptions& options)
    : options_(options), world_(std::make_unique<World>(scenario)) {
  for (size_t i = 0; i < world_->board_count(); ++i) {
    Board& b = world_->board(i);
    if (options_.flash_slot_bytes != 0) b.flash.Format(options_.flash_slot_bytes);
    boot_loaders_.push_back(std::make_unique<SimBootLoader>(&b.flash, &b.storage, kBootControlStorageOffset, &b.radio));
    resets_.push_back(std::make_unique<BoardReset>(this, i));
    BoardPlatform hw;
    hw.radio = &b.radio;
    if (options_.radio == SiteRadio::kDw3000) {
      dw3000_.push_back(std::make_unique<Dw3000SimBoard>(b.radio, world_->queue()));
      const Status s = dw3000_.back()->Init();
      if (!s.ok() && radio_status_.ok()) {
        radio_status_ = Status(s.code(), "board " + std::to_string(b.id()) + ": " + s.message());
      }
      hw.radio = &dw3000_.back()->driver();
    }
    hw.clock = &b.clock;
    hw.storage = &b.storage;
    hw.udp = options_.gateway ? &b.udp : nullptr;
    hw.io = &b.io;
    hw.flash = &b.flash;
    hw.ble = &b.ble;
    hw.reset = resets_.back().get();
    platforms_.push_back(hw);
    provisioning_.push_back(ScenarioProvisioning(b, options_));
    firmware_.push_back(std::make_unique<uwb::Board>(hw, provisioning_.back()));
  }
}

void SimSite::ScheduleReset(size_t i) {
  // After the firmware's current call returns: the Board that asked is destroyed by the reset.
  world_->queue().Schedule(world_->now_ps(), [this, i] { ResetBoard(i).IgnoreError(); });
}

Status SimSite::ResetBoard(size_t i) {
  Board& b = world_->board(i);
  b.radio.SetEventSink(nullptr);
  b.clock.SetTimerSink(nullptr);
  b.clock.CancelTimer();
  b.radio.Idle();
  boot_loaders_[i]->Reset();
  firmware_[i] = std::make_unique<uwb::Board>(platforms_[i], provisioning_[i]);
  if (observer_ != nullptr) firmware_[i]->SetObserver(observer_);
  return firmware_[i]->Boot();
}

SimSite::~SimSite() {
  // Detach the firmware from the platform before either goes away.
  for (size_t i = 0; i < world_->board_count(); ++i) {
    world_->board(i).radio.SetEventSink(nullptr);
    world_->board(i).clock.SetTimerSink(nullptr);
    world_->board(i).clock.CancelTimer();
  }
  firmware_.clear();
  dw3000_.clear();
}

Status SimSite::Boot() {
  if (!radio_status_.ok()) return radio_status_;
  uint32_t tag_slot = 0;
  for (size_t i = 0; i < firmware_.size(); ++i) {
    Board& b = world_->board(i);
    if (options_.preconfigured && !IsFactoryNew(options_, b.id())) {
      const uint32_t slot = b.role == BoardRole::kTag ? tag_slot++ : 0;
      std::optional<double> height;
      if (b.role == BoardRole::kTag) height = b.configured_position.z();
      const Status s = firmware_[i]->StoreConfig(ScenarioConfig(
          *world_, options_.calibrated_antenna_delays, slot, options_.min_slot_length_us, height));
      if (!s.ok()) return s;
    }
    boot_loaders_[i]->Reset();
    const Status s = firmware_[i]->Boot();
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

void SimSite::SetObserver(BoardObserver* observer) {
  observer_ = observer;
  for (auto& f : firmware_) f->SetObserver(observer);
}

}  // namespace uwb::sim
