#include "firmware/sim/sim_radio.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "core/time/device_time.h"
#include "firmware/sim/airtime.h"

namespace uwb::sim {
namespace {

constexpr long double kTicksPerPs = static_cast<long double>(kDeviceTicksPerSecond) * 1e-12L;
// DW3000 carrier-integrator clock offset resolution: 2^-26 as a ratio.
constexpr double kClockOffsetLsbPpm = 1e6 / 67108864.0;

}  // namespace

SimRadio::SimRadio(Medium& medium, SimRadioParams params)
    : medium_(medium), params_(std::move(params)), clock_(params_.clock) {
  medium_.Attach(this);
}

SimRadio::~SimRadio() { medium_.Detach(this); }

Eigen::Vector3d SimRadio::PositionAt(int64_t t_ps) const {
  return params_.position ? params_.position(t_ps) : Eigen::Vector3d::Zero();
}

Status SimRadio::Configure(const hal::PhyConfig& phy) {
  if (down_) return Status(StatusCode::kUnavailable, "radio: did not come up");
  const Status s = ValidatePhy(phy);
  if (!s.ok()) return s;
  Idle();
  phy_ = phy;
  return Status::Ok();
}

void SimRadio::SetAntennaDelays(uint16_t tx_ticks, uint16_t rx_ticks) {
  tx_antd_ = tx_ticks;
  rx_antd_ = rx_ticks;
}

uint64_t SimRadio::DeviceTime() const { return clock_.TimestampAt(medium_.queue().now_ps()); }

void SimRadio::Deliver(hal::RadioEvent e) {
  if (sink_ != nullptr) sink_->OnRadioEvent(e);
}

Status SimRadio::Transmit(const uint8_t* payload, size_t len, const hal::TxRequest& req) {
  if (down_) return Status(StatusCode::kUnavailable, "radio: did not come up");
  if (len > hal::kMaxFramePayloadBytes || (len > 0 && payload == nullptr)) {
    return Status(StatusCode::kInvalidArgument, "frame too long");
  }
  if (state_ == State::kTxPending || state_ == State::kTransmitting) {
    return Status(StatusCode::kFailedPrecondition, "transmitter busy");
  }
  EventQueue& q = medium_.queue();
  const int64_t now = q.now_ps();
  const long double now_ticks = clock_.TicksAt(now);
  const FrameTiming timing = FrameAirtime(phy_, len + 2);
  const long double shr_ticks = static_cast<long double>(timing.shr_s * kDeviceTicksPerSecond);

  long double rmarker_digital;  // unwrapped device ticks of the digital RMARKER
  if (req.delayed) {
    const long double now_floor = std::floor(now_ticks);
    const uint64_t now_reg = WrapDeviceTime(static_cast<uint64_t>(now_floor));
    const int64_t ahead = DeviceTimeDiff(DelayedTxTime(req.tx_time_ticks), now_reg);
    if (static_cast<long double>(ahead) < shr_ticks) {
      ++medium_.mutable_counters().late_tx;
      medium_.Trace({now, id(), TraceKind::kLateTx, 0, req.tx_time_ticks});
      return Status(StatusCode::kFailedPrecondition, "delayed TX time is late");
    }
    rmarker_digital = now_floor + static_cast<long double>(ahead);
  } else {
    const long double g = static_cast<long double>(kDelayedTxGranularityTicks);
    rmarker_digital = std::ceil((now_ticks + shr_ticks) / g) * g;
  }
  // Leave RX (the DW3000 turns the receiver off to transmit).
  ++generation_;
  locked_.reset();
  state_ = State::kTxPending;

  tx_timestamp_ = WrapDeviceTime(static_cast<uint64_t>(rmarker_digital) + tx_antd_);
  auto f = std::make_shared<AirFrame>();
  f->sender_id = id();
  f->phy = phy_;
  f->payload.assign(payload, payload + len);
  f->rmarker_ps =
      clock_.TimeAtTicks(rmarker_digital + static_cast<long double>(params_.true_tx_antenna_delay_ticks));
  f->start_ps = f->rmarker_ps - timing.rmarker_ps;
  f->end_ps = f->start_ps + timing.total_ps;
  tx_frame_ = f;

  const uint64_t gen = generation_;
  q.Schedule(f->start_ps, [this, gen, f] {
    if (gen != generation_) return;
    state_ = State::kTransmitting;
    f->sender_ppm = clock_.PpmAt(f->rmarker_ps);
    f->position = PositionAt(f->rmarker_ps);
    medium_.Launch(f, this);
    medium_.Trace({medium_.queue().now_ps(), id(), TraceKind::kTxStart, 0, tx_timestamp_});
  });
  q.Schedule(f->end_ps, [this, gen, req] {
    if (gen != generation_) return;
    state_ = State::kIdle;
    tx_frame_.reset();
    medium_.Trace({medium_.queue().now_ps(), id(), TraceKind::kTxDone, 0, tx_timestamp_});
    if (req.rx_after_tx) {
      state_ = State::kRxDelay;
      const int64_t delay =
          clock_.LocalToTrueDurationPs(medium_.queue().now_ps(), req.rx_after_tx_delay_us * 1e-6);
      const uint64_t g2 = generation_;
      const uint32_t timeout = req.rx_timeout_us;
      medium_.queue().Schedule(medium_.queue().now_ps() + delay, [this, g2, timeout] {
        if (g2 == generation_ && state_ == State::kRxDelay) EnableRx(timeout);
      });
    }
    Deliver(hal::RadioEvent::kPacketSent);
  });
  return Status::Ok();
}

Status SimRadio::StartReceive(uint32_t timeout_us) {
  if (down_) return Status(StatusCode::kUnavailable, "radio: did not come up");
  if (state_ == State::kTxPending || state_ == State::kTransmitting) {
    return Status(StatusCode::kFailedPrecondition, "transmitter busy");
  }
  ++generation_;
  EnableRx(timeout_us);
  return Status::Ok();
}

void SimRadio::EnableRx(uint32_t timeout_us) {
  state_ = State::kListening;
  locked_.reset();
  if (timeout_us == 0) return;
  EventQueue& q = medium_.queue();
  const int64_t dt = clock_.LocalToTrueDurationPs(q.now_ps(), timeout_us * 1e-6);
  const uint64_t gen = generation_;
  q.Schedule(q.now_ps() + dt, [this, gen] {
    if (gen != generation_ || state_ != State::kListening) return;
    state_ = State::kIdle;
    ++medium_.mutable_counters().rx_timeouts;
    medium_.Trace({medium_.queue().now_ps(), id(), TraceKind::kRxTimeout, 0, 0});
    Deliver(hal::RadioEvent::kReceiveTimeout);
  });
}

void SimRadio::Idle() {
  if (state_ == State::kTransmitting && tx_frame_) {
    tx_frame_->abort_ps = medium_.queue().now_ps();
    ++medium_.mutable_counters().aborted_tx;
  }
  tx_frame_.reset();
  ++generation_;
  locked_.reset();
  state_ = State::kIdle;
}

size_t SimRadio::ReadRxFrame(uint8_t* out, size_t capacity) const {
  if (rx_len_ == 0 || capacity < rx_len_ || out == nullptr) return 0;
  std::memcpy(out, rx_buf_.data(), rx_len_);
  return rx_len_;
}

bool SimRadio::Hears(const AirFrame& f) const {
  return f.phy.channel == phy_.channel && f.phy.preamble_code == phy_.preamble_code;
}

void SimRadio::OnArrivalStart(const std::shared_ptr<Arrival>& a) {
  const AirFrame& f = *a->frame;
  for (const auto& other : active_) {
    const AirFrame& g = *other->frame;
    if (g.phy.channel != f.phy.channel || g.phy.preamble_code != f.phy.preamble_code) continue;
    a->overlapped = other->overlapped = true;
    a->interference_mw += std::pow(10.0, other->rx_dbm / 10.0);
    other->interference_mw += std::pow(10.0, a->rx_dbm / 10.0);
  }
  active_.push_back(a);
  if (!Hears(f) || !medium_.propagation().Detectable(a->rx_dbm)) return;
  if (state_ == State::kListening) {
    state_ = State::kReceiving;
    locked_ = a;
  } else if (state_ != State::kReceiving) {
    ++medium_.mutable_counters().missed_not_listening;
  }
}

void SimRadio::OnArrivalEnd(const std::shared_ptr<Arrival>& a) {
  active_.erase(std::remove(active_.begin(), active_.end(), a), active_.end());
  if (state_ != State::kReceiving || locked_ != a) return;
  locked_.reset();
  state_ = State::kIdle;
  Finish(*a);
}

void SimRadio::Finish(const Arrival& a) {
  MediumCounters& c = medium_.mutable_counters();
  const ChannelParams& p = medium_.propagation().params();
  const int64_t now = medium_.queue().now_ps();
  const AirFrame& f = *a.frame;
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(medium_.rng());
  bool ok = true;
  if (a.overlapped) {
    const bool captured =
        p.capture && a.rx_dbm - 10.0 * std::log10(a.interference_mw) >= p.capture_margin_db;
    if (!captured) {
      ++c.collisions;
      medium_.Trace({now, id(), TraceKind::kCollision, f.sender_id, 0});
      ok = false;
    }
  }
  if (ok && (f.abort_ps != std::numeric_limits<int64_t>::max() || !(f.phy == phy_) ||
             u < medium_.propagation().PacketErrorRate(a.rx_dbm))) {
    ++c.decode_failures;
    ok = false;
  }
  if (!ok) {
    medium_.Trace({now, id(), TraceKind::kRxFailed, f.sender_id, 0});
    Deliver(hal::RadioEvent::kReceiveFailed);
    return;
  }
  std::copy(f.payload.begin(), f.payload.end(), rx_buf_.begin());
  rx_len_ = f.payload.size();
  const long double ticks = clock_.TicksAt(a.rmarker_ps) +
                            static_cast<long double>(a.rmarker_frac_ps) * kTicksPerPs +
                            static_cast<long double>(params_.true_rx_antenna_delay_ticks);
  rx_timestamp_ = WrapDeviceTime(static_cast<uint64_t>(std::floor(ticks)) - rx_antd_);
  std::normal_distribution<double> unit(0.0, 1.0);
  const double offset_ppm =
      f.sender_ppm - clock_.PpmAt(a.rmarker_ps) + p.clock_offset_noise_ppm * unit(medium_.rng());
  diagnostics_.rx_dbm = params_.diagnostics ? static_cast<float>(a.reported_rx_dbm)
                                            : std::numeric_limits<float>::quiet_NaN();
  diagnostics_.fp_dbm = params_.diagnostics ? static_cast<float>(a.reported_fp_dbm)
                                            : std::numeric_limits<float>::quiet_NaN();
  diagnostics_.clock_offset_ppm =
      static_cast<float>(std::round(offset_ppm / kClockOffsetLsbPpm) * kClockOffsetLsbPpm);
  last_rx_link_ = a.link;
  ++c.frames_received;
  medium_.Trace({now, id(), TraceKind::kRxOk, f.sender_id, rx_timestamp_});
  Deliver(hal::RadioEvent::kPacketReceived);
}

}  // namespace uwb::sim
