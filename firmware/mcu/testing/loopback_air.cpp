#include "firmware/mcu/testing/loopback_air.h"

#include <cmath>
#include <cstring>

#include "core/time/device_time.h"
#include "firmware/sim/airtime.h"

namespace uwb::mcu {
namespace {

constexpr double kTicksPerPs = kDeviceTicksPerSecond * 1e-12;
constexpr double kSpeedOfLight = 299792458.0;
constexpr int64_t kPsPerUs = 1000000;
constexpr int64_t kImmediateTxLeadPs = 200 * kPsPerUs;

int64_t AntennaDelayPs(uint16_t ticks) { return std::llround(double(ticks) / kTicksPerPs); }

}  // namespace

// ---- LoopbackRadio: forwards to the air ----

Status LoopbackRadio::Configure(const hal::PhyConfig& phy) {
  Status s = sim::ValidatePhy(phy);
  if (!s.ok()) return s;
  phy_ = phy;
  Idle();
  return Status::Ok();
}

void LoopbackRadio::SetAntennaDelays(uint16_t tx_ticks, uint16_t rx_ticks) {
  tx_antd_ = tx_ticks;
  rx_antd_ = rx_ticks;
}

uint64_t LoopbackRadio::DeviceTime() const { return air_->TicksAt(*this, air_->now_ps()); }

Status LoopbackRadio::Transmit(const uint8_t* payload, size_t len, const hal::TxRequest& request) {
  return air_->Transmit(this, payload, len, request);
}

Status LoopbackRadio::StartReceive(uint32_t timeout_us) {
  if (state_ == State::kTransmitting) return Status(StatusCode::kFailedPrecondition, "transmission pending");
  air_->Listen(this, timeout_us);
  return Status::Ok();
}

void LoopbackRadio::Idle() {
  state_ = State::kOff;
  ++generation_;
}

size_t LoopbackRadio::ReadRxFrame(uint8_t* out, size_t capacity) const {
  if (rx_len_ == 0 || capacity < rx_len_) return 0;
  std::memcpy(out, rx_frame_.data(), rx_len_);
  return rx_len_;
}

// ---- LoopbackClock ----

int64_t LoopbackClock::NowNs() const { return air_->now_ps() / 1000; }

void LoopbackClock::SetTimer(int64_t deadline_ns) {
  ++generation_;
  LoopbackAir::Pending p;
  p.kind = LoopbackAir::Kind::kTimer;
  p.at_ps = deadline_ns * 1000 > air_->now_ps() ? deadline_ns * 1000 : air_->now_ps();
  p.target = size_t(this - air_->clocks_.data());
  p.generation = generation_;
  air_->Schedule(p);
}

void LoopbackClock::CancelTimer() { ++generation_; }

// ---- LoopbackAir ----

LoopbackRadio* LoopbackAir::AddRadio(double x, double y, double z, uint64_t epoch_ticks) {
  if (radio_count_ == kMaxRadios) return nullptr;
  LoopbackRadio& r = radios_[radio_count_];
  r.air_ = this;
  r.index_ = radio_count_++;
  r.x_ = x;
  r.y_ = y;
  r.z_ = z;
  r.epoch_ticks_ = epoch_ticks;
  return &r;
}

LoopbackClock* LoopbackAir::AddClock() {
  if (clock_count_ == kMaxRadios) return nullptr;
  clocks_[clock_count_].air_ = this;
  return &clocks_[clock_count_++];
}

uint64_t LoopbackAir::TicksAt(const LoopbackRadio& r, int64_t ps) const {
  return (r.epoch_ticks_ + uint64_t(std::llround(double(ps) * kTicksPerPs))) & kDeviceTimeMask;
}

// The air time at which radio `r`'s device time reads `ticks`: at or after now when less than half
// the 40-bit range ahead, else (a time already passed) before now.
int64_t LoopbackAir::PsOfTicksFromNow(const LoopbackRadio& r, uint64_t ticks) const {
  uint64_t ahead = (ticks - TicksAt(r, now_ps_)) & kDeviceTimeMask;
  const double delta = ahead < kDeviceTimeWrap / 2 ? double(ahead) : double(ahead) - double(kDeviceTimeWrap);
  return now_ps_ + std::llround(delta / kTicksPerPs);
}

Status LoopbackAir::Transmit(LoopbackRadio* r, const uint8_t* payload, size_t len, const hal::TxRequest& req) {
  if (len > hal::kMaxFramePayloadBytes) return Status(StatusCode::kInvalidArgument, "frame longer than 125 bytes");
  if (r->state_ == LoopbackRadio::State::kTransmitting) {
    return Status(StatusCode::kFailedPrecondition, "transmission pending");
  }
  const sim::FrameTiming timing = sim::FrameAirtime(r->phy_, len + 2);
  uint64_t rmarker_ticks;
  if (req.delayed) {
    rmarker_ticks = DelayedTxTime(req.tx_time_ticks);
  } else {
    const uint64_t lead = TicksAt(*r, now_ps_ + kImmediateTxLeadPs);
    rmarker_ticks = DelayedTxTime(lead + kDelayedTxGranularityTicks - 1) & kDeviceTimeMask;
  }
  const int64_t rmarker_ps = PsOfTicksFromNow(*r, rmarker_ticks);
  if (rmarker_ps - timing.rmarker_ps < now_ps_) return Status(StatusCode::kFailedPrecondition, "delayed TX late");

  Frame& f = frames_[next_frame_];
  const size_t frame = next_frame_;
  next_frame_ = (next_frame_ + 1) % kMaxFrames;
  std::memcpy(f.bytes.data(), payload, len);
  f.len = len;
  r->state_ = LoopbackRadio::State::kTransmitting;
  ++r->generation_;
  r->tx_timestamp_ = (rmarker_ticks + r->tx_antd_) & kDeviceTimeMask;

  Pending end;
  end.kind = Kind::kTxEnd;
  end.at_ps = rmarker_ps + (timing.total_ps - timing.rmarker_ps);
  end.target = r->index_;
  end.generation = r->generation_;
  end.rx_after = req.rx_after_tx;
  end.rx_delay_us = req.rx_after_tx_delay_us;
  end.timeout_us = req.rx_timeout_us;
  Schedule(end);
  for (size_t i = 0; i < radio_count_; ++i) {
    if (i == r->index_) continue;
    const LoopbackRadio& o = radios_[i];
    const double d = std::sqrt((o.x_ - r->x_) * (o.x_ - r->x_) + (o.y_ - r->y_) * (o.y_ - r->y_) +
                               (o.z_ - r->z_) * (o.z_ - r->z_));
    const int64_t tof_ps = std::llround(d / kSpeedOfLight * 1e12);
    Pending p;
    p.kind = Kind::kPreamble;
    p.rmarker_ps = rmarker_ps + AntennaDelayPs(r->tx_antd_) + tof_ps;  // at the receiver's antenna
    p.at_ps = p.rmarker_ps - timing.rmarker_ps;
    p.target = i;
    p.frame = frame;
    p.sender = r->index_;
    p.sender_generation = r->generation_;
    Schedule(p);
  }
  return Status::Ok();
}

void LoopbackAir::Listen(LoopbackRadio* r, uint32_t timeout_us) {
  r->state_ = LoopbackRadio::State::kListening;
  ++r->generation_;
  if (timeout_us == 0) return;
  Pending p;
  p.kind = Kind::kRxTimeout;
  p.at_ps = now_ps_ + int64_t{timeout_us} * kPsPerUs;
  p.target = r->index_;
  p.generation = r->generation_;
  Schedule(p);
}

void LoopbackAir::Schedule(const Pending& p) {
  for (Pending& slot : pending_) {
    if (slot.used) continue;
    slot = p;
    slot.used = true;
    slot.order = order_++;
    return;
  }
  overflow_ = true;
}

bool LoopbackAir::Run(int64_t end_ps) {
  for (;;) {
    Pending* next = nullptr;
    for (Pending& p : pending_) {
      if (!p.used || p.at_ps > end_ps) continue;
      if (next == nullptr || p.at_ps < next->at_ps || (p.at_ps == next->at_ps && p.order < next->order)) next = &p;
    }
    if (next == nullptr) break;
    const Pending p = *next;
    next->used = false;
    now_ps_ = p.at_ps;
    Dispatch(p);
  }
  if (end_ps > now_ps_) now_ps_ = end_ps;
  return !overflow_;
}

void LoopbackAir::Dispatch(const Pending& p) {
  if (p.kind == Kind::kTimer) {
    LoopbackClock& c = clocks_[p.target];
    if (p.generation == c.generation_ && c.sink_ != nullptr) c.sink_->OnTimer();
    return;
  }
  LoopbackRadio& r = radios_[p.target];
  using State = LoopbackRadio::State;
  auto deliver = [&r](hal::RadioEvent e) {
    if (r.sink_ != nullptr) r.sink_->OnRadioEvent(e);
  };
  switch (p.kind) {
    case Kind::kPreamble: {
      if (radios_[p.sender].generation_ != p.sender_generation) return;  // sender aborted
      if (r.state_ == State::kReceiving) {
        r.rx_corrupt_ = true;  // overlapping frames
        return;
      }
      if (r.state_ != State::kListening) return;
      r.state_ = State::kReceiving;
      ++r.generation_;
      r.rx_corrupt_ = false;
      const sim::FrameTiming timing = sim::FrameAirtime(r.phy_, frames_[p.frame].len + 2);
      Pending end = p;
      end.kind = Kind::kRxEnd;
      end.at_ps = p.rmarker_ps + AntennaDelayPs(r.rx_antd_) + (timing.total_ps - timing.rmarker_ps);
      end.generation = r.generation_;
      Schedule(end);
      return;
    }
    case Kind::kRxEnd: {
      if (p.generation != r.generation_) return;
      r.state_ = State::kOff;
      ++r.generation_;
      if (r.rx_corrupt_) {
        deliver(hal::RadioEvent::kReceiveFailed);
        return;
      }
      const Frame& f = frames_[p.frame];
      std::memcpy(r.rx_frame_.data(), f.bytes.data(), f.len);
      r.rx_len_ = f.len;
      // Digital RMARKER = antenna arrival + RX antenna delay; the timestamp takes the delay off again.
      r.rx_timestamp_ = TicksAt(r, p.rmarker_ps);
      r.diagnostics_ = {settings_.rx_dbm, settings_.fp_dbm, 0.0f};
      ++r.frames_received_;
      deliver(hal::RadioEvent::kPacketReceived);
      return;
    }
    case Kind::kTxEnd: {
      if (p.generation != r.generation_) return;
      r.state_ = State::kOff;
      ++r.generation_;
      ++r.frames_sent_;
      if (p.rx_after) {
        Pending en;
        en.kind = Kind::kRxEnable;
        en.at_ps = now_ps_ + int64_t{p.rx_delay_us} * kPsPerUs;
        en.target = p.target;
        en.generation = r.generation_;
        en.timeout_us = p.timeout_us;
        Schedule(en);
      }
      deliver(hal::RadioEvent::kPacketSent);
      return;
    }
    case Kind::kRxTimeout:
      if (p.generation != r.generation_ || r.state_ != State::kListening) return;
      r.state_ = State::kOff;
      ++r.generation_;
      deliver(hal::RadioEvent::kReceiveTimeout);
      return;
    case Kind::kRxEnable:
      if (p.generation == r.generation_) Listen(&r, p.timeout_us);
      return;
    case Kind::kTimer:
      return;
  }
}

}  // namespace uwb::mcu
