// ClockSync: one anchor's DW3000 clock modelled against the reference anchor's, from sync frames.
//
// The reference anchor transmits a sync frame every P ms carrying its own TX timestamp T_k (40-bit
// reference ticks, exact: a delayed TX). Anchor A timestamps the frame on RX at r_k (40-bit local
// ticks). With the surveyed reference-to-A distance d, the frame reached A at reference time
//   T_k + tof,   tof = d / c  (in ticks; the reference/A rate difference over a ToF is < 1e-3 ticks).
// The model maps A's local time l to reference time:
//   ref(l) = R + (l - L) + o + e * s + d_e * s^2 / 2,   s = (l - L) * tick seconds,
// where (L, R) is the integer base point of the last accepted sync (L local, R = T + round(tof)
// reference, both 40-bit), o the offset at L in ticks (small: |o| < 1 after every update), e the rate
// of the reference clock against A's minus 1 in reference ticks per local second (1 ppm = 63 897.6
// ticks/s) and d_e its drift (ticks/s^2, optional). A Kalman filter on (o, e, d_e) tracks it: a rate
// random walk (process noise from the crystal's drift, ClockSyncOptions) and a white timestamp noise
// per sync frame. Timestamps stay integers (40-bit, wrap-safe through DeviceTimeDiff); only small
// offsets relative to the last sync are Scalar, so the float build (MCU) keeps ~0.05 tick precision.
//
// Acquisition: the first accepted sync sets the base point, the second gives the rate from the two
// points (a well-conditioned start for float); from then on the filter runs. States:
//   kUnsynced  fewer than two syncs since start or since a reset; ToReference fails (kUnavailable);
//   kSynced    converting;
//   kLost      the last sync is older than max_gap_s (missed frames) or max_consecutive_rejects
//              syncs in a row failed the innovation gate (a clock jump, an anchor reboot, a
//              reference change); ToReference fails; the next sync restarts acquisition.
// ToReference converts a local RX timestamp of a blink to reference time: by interpolation when it
// lies between the previous and the last sync (the gateway's normal path: it waits for the next
// sync; the previous sync's offset is smoothed with the last one's measurement), by extrapolation from the last sync otherwise (at most max_gap_s ahead), with the
// variance of that conversion.
//
// Units: ticks of the DW3000 (15.65 ps), seconds. No heap, no exceptions, fixed size. Not
// thread-safe: one object per anchor, owned and driven by one thread.
#pragma once

#include <cstdint>

#include "core/common/scalar.h"
#include "core/common/status.h"

namespace uwb {

struct ClockSyncOptions {
  // Nominal sync period of the reference, seconds (used for the gap check and reporting).
  Scalar sync_period_s = Scalar(0.1);
  // The model is lost when no sync was accepted for longer than this (local seconds), e.g. 3.5
  // periods = 3 missed frames. Must be < 8 s (half the 40-bit wrap, ~17.2 s, minus margin).
  Scalar max_gap_s = Scalar(0.35);
  // Standard deviation of one sync measurement (anchor RX timestamp noise plus the reference's TX
  // timestamp error), ticks. DW3000 RX timestamps: ~5-10 ticks (80-150 ps).
  Scalar timestamp_sigma_ticks = Scalar(9);
  // Rate random walk of the pair of crystals, ppm / sqrt(s) (the simulator's
  // clock_drift_ppm_per_sqrt_s, times sqrt(2) for two independent clocks).
  Scalar rate_walk_ppm_per_sqrt_s = Scalar(0.014);
  // Estimate a rate drift state (ppm/s) as well; its random walk, ppm / s / sqrt(s).
  bool estimate_drift = false;
  Scalar drift_walk_ppm_per_s_sqrt_s = Scalar(0.0001);
  // A sync whose innovation exceeds this many sigma is rejected...
  Scalar innovation_gate_sigma = Scalar(6);
  // ...and widens the rate uncertainty by the rate it implies (a rate step is accepted on the next
  // sync that agrees); this many rejected in a row mean the clock jumped: kLost, re-acquire on the
  // next sync.
  int max_consecutive_rejects = 3;
  // Two syncs whose local and reference intervals differ by more than this are inconsistent
  // (two crystals of +/-20 ppm differ by at most 40 ppm; the rest is margin), ppm.
  Scalar max_abs_rate_ppm = Scalar(100);
};

// One received sync frame: the reference's TX timestamp it carries and the anchor's RX timestamp.
struct SyncObservation {
  uint64_t reference_tx_ticks = 0;  // 40-bit, reference clock (the frame's TX time, antenna delay applied)
  uint64_t local_rx_ticks = 0;      // 40-bit, this anchor's clock (antenna delay applied)
};

// A time in the reference anchor's clock: an integer 40-bit tick plus a fraction.
struct ReferenceTime {
  uint64_t ticks = 0;        // 40-bit reference ticks
  Scalar fraction = 0;       // ticks, in [-0.5, 0.5]
  Scalar sigma_ticks = 0;    // standard deviation of the conversion (model only, not the RX noise)
  bool interpolated = false; // between two syncs (true) or extrapolated from the last (false)
};

// (a - b) in ticks (wrap-safe), as Scalar; valid while the true interval is < ~8.6 s.
Scalar ReferenceTimeDiffTicks(const ReferenceTime& a, const ReferenceTime& b);

enum class ClockSyncState : uint8_t { kUnsynced, kSynced, kLost };
const char* ClockSyncStateName(ClockSyncState s);

struct ClockSyncStats {
  uint32_t accepted = 0;     // syncs used
  uint32_t rejected = 0;     // syncs that failed the gate or the consistency check
  uint32_t resets = 0;       // re-acquisitions after kLost
  Scalar last_innovation_ticks = 0;
};

class ClockSync {
 public:
  ClockSync() = default;

  // kInvalidArgument for a bad option (named) or a negative / non-finite distance.
  // `reference_distance_m`: surveyed distance from the reference anchor's antenna to this one's.
  Status Configure(const ClockSyncOptions& options, double reference_distance_m);

  // Feed one sync frame, in RX order. Returns OK when it was used; kOutOfRange when rejected by the
  // gate or the rate check (counted; after max_consecutive_rejects the model turns kLost);
  // kFailedPrecondition before Configure.
  Status AddSync(const SyncObservation& sync);

  // Call with any recent local timestamp (e.g. of a blink) to detect missed syncs: turns kLost
  // when `local_now_ticks` is more than max_gap_s after the last accepted sync.
  void CheckGap(uint64_t local_now_ticks);

  // Reference time of a local RX timestamp. kUnavailable when unsynced or lost, kOutOfRange when
  // the timestamp is before the previous sync or more than max_gap_s after the last.
  Result<ReferenceTime> ToReference(uint64_t local_rx_ticks) const;

  ClockSyncState state() const { return state_; }
  const ClockSyncStats& stats() const { return stats_; }
  // Current rate of the reference against this clock, ppm (positive: the reference runs faster).
  Scalar rate_ppm() const;
  // Standard deviation of the offset at the last sync, ticks.
  Scalar offset_sigma_ticks() const;

 private:
  struct Point {  // a filtered sync: reference time at local time `local`
    uint64_t local = 0;
    uint64_t ref = 0;  // integer part
    Scalar o = 0;      // fraction, ticks
    Scalar var = 0;    // ticks^2
  };
  void Reset();
  void Predict(Scalar dt_s, Scalar x[3], Scalar p[3][3]) const;
  void Normalise();

  ClockSyncOptions options_;
  bool configured_ = false;
  int64_t tof_int_ = 0;     // ToF, integer ticks
  Scalar tof_frac_ = 0;     // and the fraction
  ClockSyncState state_ = ClockSyncState::kUnsynced;
  int syncs_in_acquisition_ = 0;
  int consecutive_rejects_ = 0;
  Point prev_;              // the sync before the last (valid when has_prev_)
  bool has_prev_ = false;
  uint64_t base_local_ = 0; // L
  uint64_t base_ref_ = 0;   // R
  Scalar x_[3] = {0, 0, 0}; // o (ticks), e (ticks/s), d_e (ticks/s^2)
  Scalar p_[3][3] = {};
  Scalar q_rate_ = 0;       // (ticks/s)^2 / s
  Scalar q_drift_ = 0;      // (ticks/s^2)^2 / s
  ClockSyncStats stats_;
};

}  // namespace uwb
