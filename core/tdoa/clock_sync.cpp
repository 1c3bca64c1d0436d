#include "core/tdoa/clock_sync.h"

#include <cmath>

#include "core/time/device_time.h"

namespace uwb {
namespace {

// Reference ticks per local second per ppm of rate difference.
constexpr Scalar kTicksPerSecondPerPpm = static_cast<Scalar>(1e-6 * kDeviceTicksPerSecond);

// Intervals here are < 8 s (< 2^39 ticks): in float, 6e-8 relative, enough for a rate term.
Scalar TicksToSeconds(int64_t ticks) { return static_cast<Scalar>(ticks) * static_cast<Scalar>(kDeviceTickSeconds); }

bool FinitePositive(Scalar v) { return std::isfinite(v) && v > 0; }

// Variance, per unit rate-walk intensity, of an integrated random walk pinned at 0 and `span`,
// `t` after the first point: t^3/3 - 3 (t^2 span/2 - t^3/6)^2 / span^3. (The rates at the two ends
// are not pinned, so this over-states the interpolation error of a well-tracked rate: conservative.)
Scalar BridgeVariance(Scalar t, Scalar span) {
  if (!(span > 0)) return 0;
  const Scalar c = t * t * span / Scalar(2) - t * t * t / Scalar(6);
  const Scalar v = t * t * t / Scalar(3) - Scalar(3) * c * c / (span * span * span);
  return std::fmax(v, Scalar(0));
}

}  // namespace

Scalar ReferenceTimeDiffTicks(const ReferenceTime& a, const ReferenceTime& b) {
  return static_cast<Scalar>(DeviceTimeDiff(a.ticks, b.ticks)) + (a.fraction - b.fraction);
}

const char* ClockSyncStateName(ClockSyncState s) {
  switch (s) {
    case ClockSyncState::kUnsynced: return "unsynced";
    case ClockSyncState::kSynced: return "synced";
    case ClockSyncState::kLost: return "lost";
  }
  return "?";
}

Status ClockSync::Configure(const ClockSyncOptions& o, double reference_distance_m) {
  if (!FinitePositive(o.sync_period_s)) {
    return Status(StatusCode::kInvalidArgument, "clock sync: sync_period_s must be > 0");
  }
  if (!FinitePositive(o.max_gap_s) || o.max_gap_s >= Scalar(8) || o.max_gap_s < o.sync_period_s) {
    return Status(StatusCode::kInvalidArgument, "clock sync: max_gap_s must be in [sync_period_s, 8 s)");
  }
  if (!FinitePositive(o.timestamp_sigma_ticks)) {
    return Status(StatusCode::kInvalidArgument, "clock sync: timestamp_sigma_ticks must be > 0");
  }
  if (!std::isfinite(o.rate_walk_ppm_per_sqrt_s) || o.rate_walk_ppm_per_sqrt_s < 0 ||
      !std::isfinite(o.drift_walk_ppm_per_s_sqrt_s) || o.drift_walk_ppm_per_s_sqrt_s < 0) {
    return Status(StatusCode::kInvalidArgument, "clock sync: random walks must be finite and >= 0");
  }
  if (!FinitePositive(o.innovation_gate_sigma) || o.max_consecutive_rejects < 1) {
    return Status(StatusCode::kInvalidArgument, "clock sync: gate must be > 0 and max_consecutive_rejects >= 1");
  }
  if (!FinitePositive(o.max_abs_rate_ppm)) {
    return Status(StatusCode::kInvalidArgument, "clock sync: max_abs_rate_ppm must be > 0");
  }
  if (!std::isfinite(reference_distance_m) || reference_distance_m < 0 || reference_distance_m > 10000) {
    return Status(StatusCode::kInvalidArgument, "clock sync: reference distance must be in [0, 10 km]");
  }
  options_ = o;
  const double tof_ticks = MetresToDeviceTicks(reference_distance_m);
  tof_int_ = static_cast<int64_t>(std::floor(tof_ticks));
  tof_frac_ = static_cast<Scalar>(tof_ticks - static_cast<double>(tof_int_));
  const Scalar rate_walk = o.rate_walk_ppm_per_sqrt_s * kTicksPerSecondPerPpm;
  const Scalar drift_walk = o.drift_walk_ppm_per_s_sqrt_s * kTicksPerSecondPerPpm;
  q_rate_ = rate_walk * rate_walk;
  q_drift_ = o.estimate_drift ? drift_walk * drift_walk : Scalar(0);
  configured_ = true;
  stats_ = ClockSyncStats{};
  Reset();
  state_ = ClockSyncState::kUnsynced;
  return Status::Ok();
}

void ClockSync::Reset() {
  syncs_in_acquisition_ = 0;
  consecutive_rejects_ = 0;
  has_prev_ = false;
  for (int i = 0; i < 3; ++i) {
    x_[i] = 0;
    for (int j = 0; j < 3; ++j) p_[i][j] = 0;
  }
}

void ClockSync::Normalise() {
  const Scalar whole = std::round(x_[0]);
  base_ref_ = DeviceTimeAdd(base_ref_, static_cast<int64_t>(whole));
  x_[0] -= whole;
}

// x <- F x, P <- F P F^T + Q for a step of dt_s local seconds.
void ClockSync::Predict(Scalar dt, Scalar x[3], Scalar p[3][3]) const {
  const Scalar f[3][3] = {{1, dt, dt * dt / 2}, {0, 1, dt}, {0, 0, 1}};
  Scalar nx[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) nx[i] += f[i][j] * x[j];
  Scalar fp[3][3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) fp[i][j] += f[i][k] * p[k][j];
  Scalar np[3][3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) np[i][j] += fp[i][k] * f[j][k];
  const Scalar dt2 = dt * dt, dt3 = dt2 * dt;
  np[0][0] += q_rate_ * dt3 / 3 + q_drift_ * dt3 * dt2 / 20;
  np[0][1] += q_rate_ * dt2 / 2 + q_drift_ * dt2 * dt2 / 8;
  np[1][1] += q_rate_ * dt + q_drift_ * dt3 / 3;
  np[0][2] += q_drift_ * dt3 / 6;
  np[1][2] += q_drift_ * dt2 / 2;
  np[2][2] += q_drift_ * dt;
  np[1][0] = np[0][1];
  np[2][0] = np[0][2];
  np[2][1] = np[1][2];
  for (int i = 0; i < 3; ++i) {
    x[i] = nx[i];
    for (int j = 0; j < 3; ++j) p[i][j] = np[i][j];
  }
}

Status ClockSync::AddSync(const SyncObservation& sync) {
  if (!configured_) return Status(StatusCode::kFailedPrecondition, "clock sync: not configured");
  const uint64_t rx = WrapDeviceTime(sync.local_rx_ticks);
  const uint64_t arrival_ref = DeviceTimeAdd(sync.reference_tx_ticks, tof_int_);  // + tof_frac_
  const Scalar var_meas = options_.timestamp_sigma_ticks * options_.timestamp_sigma_ticks;

  if (state_ == ClockSyncState::kLost) {
    ++stats_.resets;
    Reset();
    state_ = ClockSyncState::kUnsynced;
  }
  const auto start_acquisition = [&]() {
    Reset();
    base_local_ = rx;
    base_ref_ = arrival_ref;
    x_[0] = tof_frac_;
    p_[0][0] = var_meas;
    Normalise();
    syncs_in_acquisition_ = 1;
    ++stats_.accepted;
    stats_.last_innovation_ticks = 0;
  };
  if (syncs_in_acquisition_ == 0) {
    start_acquisition();
    return Status::Ok();
  }

  const int64_t dt_ticks = DeviceTimeDiff(rx, base_local_);
  if (dt_ticks <= 0) {
    ++stats_.rejected;
    return Status(StatusCode::kOutOfRange, "clock sync: sync RX time not after the last sync (out of order)");
  }
  const Scalar dt = TicksToSeconds(dt_ticks);
  if (dt > options_.max_gap_s) {
    // Too many syncs missed to bridge: start again from this one.
    if (state_ == ClockSyncState::kSynced) ++stats_.resets;
    state_ = ClockSyncState::kUnsynced;
    start_acquisition();
    return Status::Ok();
  }
  // Measured offset at rx relative to R + dt_ticks, ticks.
  const Scalar z = static_cast<Scalar>(DeviceTimeDiff(arrival_ref, DeviceTimeAdd(base_ref_, dt_ticks))) + tof_frac_;
  const Scalar max_rate = options_.max_abs_rate_ppm * kTicksPerSecondPerPpm;
  if (std::fabs(z - x_[0]) > max_rate * dt) {
    ++stats_.rejected;
    if (++consecutive_rejects_ >= options_.max_consecutive_rejects) {
      state_ = ClockSyncState::kLost;
      syncs_in_acquisition_ = 0;
    }
    return Status(StatusCode::kOutOfRange, "clock sync: sync interval disagrees with the local one beyond max_abs_rate_ppm");
  }

  if (syncs_in_acquisition_ == 1) {
    // Two-point start: rate from the two syncs; covariance of that estimate.
    prev_ = Point{base_local_, base_ref_, x_[0], p_[0][0]};
    has_prev_ = true;
    x_[1] = (z - x_[0]) / dt;
    x_[0] = z;
    x_[2] = 0;
    for (auto& row : p_)
      for (Scalar& v : row) v = 0;
    p_[0][0] = var_meas;
    p_[0][1] = p_[1][0] = var_meas / dt;
    p_[1][1] = Scalar(2) * var_meas / (dt * dt);
    if (options_.estimate_drift) {
      const Scalar prior = Scalar(0.1) * kTicksPerSecondPerPpm;  // 0.1 ppm/s
      p_[2][2] = prior * prior;
    }
    base_local_ = rx;
    base_ref_ = DeviceTimeAdd(base_ref_, dt_ticks);
    Normalise();
    syncs_in_acquisition_ = 2;
    consecutive_rejects_ = 0;
    state_ = ClockSyncState::kSynced;
    ++stats_.accepted;
    stats_.last_innovation_ticks = 0;
    return Status::Ok();
  }

  Scalar x[3] = {x_[0], x_[1], x_[2]};
  Scalar p[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) p[i][j] = p_[i][j];
  Predict(dt, x, p);
  const Scalar y = z - x[0];
  const Scalar s = p[0][0] + var_meas;
  stats_.last_innovation_ticks = y;
  if (std::fabs(y) > options_.innovation_gate_sigma * std::sqrt(s)) {
    ++stats_.rejected;
    if (++consecutive_rejects_ >= options_.max_consecutive_rejects) {
      state_ = ClockSyncState::kLost;
      syncs_in_acquisition_ = 0;
    } else {
      // Not used, but it may be a real rate step (crystals change rate in steps, e.g. with
      // temperature): widen the rate uncertainty by the rate this innovation implies, so that the
      // next sync, if it agrees, is accepted and corrects the rate (an isolated bad stamp is
      // rejected and the model recovers on the next good sync).
      const Scalar rate_step = y / dt;
      p_[1][1] += rate_step * rate_step;
    }
    return Status(StatusCode::kOutOfRange, "clock sync: sync innovation beyond the gate");
  }
  consecutive_rejects_ = 0;
  // The previous sync's offset smoothed by this measurement (a fixed-lag-1 Rauch-Tung-Striebel step:
  // with h = [1, dt, dt^2/2], o_s = o + (P h)_0 y / S, var_s = P_00 - (P h)_0^2 / S). Interpolation
  // between the two syncs then uses the best estimate of both ends.
  const Scalar ph0 = p_[0][0] + dt * p_[0][1] + dt * dt / 2 * p_[0][2];
  prev_ = Point{base_local_, base_ref_, x_[0] + ph0 * y / s, std::fmax(p_[0][0] - ph0 * ph0 / s, Scalar(0))};
  has_prev_ = true;
  Scalar k[3];
  for (int i = 0; i < 3; ++i) k[i] = p[i][0] / s;
  for (int i = 0; i < 3; ++i) x_[i] = x[i] + k[i] * y;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) p_[i][j] = p[i][j] - k[i] * p[0][j];
  for (int i = 0; i < 3; ++i)
    for (int j = i + 1; j < 3; ++j) p_[i][j] = p_[j][i] = (p_[i][j] + p_[j][i]) / 2;
  if (!options_.estimate_drift) {
    x_[2] = 0;
    p_[0][2] = p_[1][2] = p_[2][0] = p_[2][1] = p_[2][2] = 0;
  }
  base_local_ = rx;
  base_ref_ = DeviceTimeAdd(base_ref_, dt_ticks);
  Normalise();
  ++stats_.accepted;
  return Status::Ok();
}

void ClockSync::CheckGap(uint64_t local_now_ticks) {
  if (state_ != ClockSyncState::kSynced) return;
  const int64_t dt = DeviceTimeDiff(WrapDeviceTime(local_now_ticks), base_local_);
  if (TicksToSeconds(dt) > options_.max_gap_s) {
    state_ = ClockSyncState::kLost;
    syncs_in_acquisition_ = 0;
  }
}

Result<ReferenceTime> ClockSync::ToReference(uint64_t local_rx_ticks) const {
  if (state_ != ClockSyncState::kSynced) {
    return Status(StatusCode::kUnavailable, state_ == ClockSyncState::kLost ? "clock sync: lost (missed syncs or a clock jump)"
                                                                            : "clock sync: not synced yet (needs two syncs)");
  }
  const uint64_t l = WrapDeviceTime(local_rx_ticks);
  const int64_t dt_ticks = DeviceTimeDiff(l, base_local_);
  ReferenceTime out;
  Scalar o = 0;
  Scalar var = 0;
  uint64_t base = 0;
  if (dt_ticks >= 0) {
    const Scalar dt = TicksToSeconds(dt_ticks);
    if (dt > options_.max_gap_s) {
      return Status(StatusCode::kOutOfRange, "clock sync: timestamp more than max_gap_s after the last sync");
    }
    const Scalar h[3] = {1, dt, dt * dt / 2};
    o = x_[0] + h[1] * x_[1] + h[2] * x_[2];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) var += h[i] * p_[i][j] * h[j];
    var += q_rate_ * dt * dt * dt / 3;
    base = DeviceTimeAdd(base_ref_, dt_ticks);
  } else {
    const int64_t t1_ticks = has_prev_ ? DeviceTimeDiff(l, prev_.local) : -1;
    if (t1_ticks < 0) {
      return Status(StatusCode::kOutOfRange, "clock sync: timestamp before the previous sync");
    }
    const int64_t span_ticks = DeviceTimeDiff(base_local_, prev_.local);
    // Reference interval minus local interval between the two syncs: small (rate * span).
    const Scalar excess = static_cast<Scalar>(DeviceTimeDiff(base_ref_, prev_.ref) - span_ticks) + (x_[0] - prev_.o);
    const Scalar a = static_cast<Scalar>(t1_ticks) / static_cast<Scalar>(span_ticks);  // in [0, 1]
    o = prev_.o + a * excess;
    var = (1 - a) * (1 - a) * prev_.var + a * a * p_[0][0] +
          q_rate_ * BridgeVariance(TicksToSeconds(t1_ticks), TicksToSeconds(span_ticks));
    base = DeviceTimeAdd(prev_.ref, t1_ticks);
    out.interpolated = true;
  }
  const Scalar whole = std::round(o);
  out.ticks = DeviceTimeAdd(base, static_cast<int64_t>(whole));
  out.fraction = o - whole;
  out.sigma_ticks = std::sqrt(std::fmax(var, Scalar(0)));
  return out;
}

Scalar ClockSync::rate_ppm() const { return x_[1] / kTicksPerSecondPerPpm; }

Scalar ClockSync::offset_sigma_ticks() const { return std::sqrt(std::fmax(p_[0][0], Scalar(0))); }

}  // namespace uwb
