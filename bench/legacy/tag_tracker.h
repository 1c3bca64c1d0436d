// FROZEN BASELINE for bench/accuracy_bench ("legacy"): core/estimation/tag_tracker.h as of commit
// 57c32b1, before issue 11 replaced the tracker. Copied verbatim; the only changes are the namespace
// (uwb::legacy, so it links beside the current core TagTracker), and this note.
// Do not fix or tune it: it is the yardstick. The core headers it includes are shared.
//
// TagTracker: the estimator every part of the system runs for one tag (tag firmware, gateway
// cross-check, `uwbctl replay`).
//
// A constant-velocity extended Kalman filter (3D, or 2D with a known height) fed by sequential scalar
// range updates, each predicted to its own timestamp, with Joseph-form covariance updates,
// chi-square gating with recovery, NLOS inflation/rejection from the diagnostics, optional per-anchor
// range bias, and acquisition/re-acquisition from multilateration. Every measurement, fused or not,
// yields a MeasurementStatus record (in the spirit of PX4's aid-source status).
//
// Time: `t_ns` is the caller's monotonic time base in nanoseconds (board time on a tag, receive or
// board time on the gateway, the log's column in replay). Measurements older than the filter time
// are rejected as kRejectedStale (out-of-sequence measurements are not retro-fitted).
// Frame: site frame, metres, z up.
// Memory: fixed-size members only; no heap after construction; sizeof(TagTracker) stays well under
// 4 KiB. Ownership: the AnchorTable is borrowed and must outlive the tracker.
// Thread-safety: none; one thread per tracker.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/common/scalar.h"
#include "core/common/status.h"
#include "core/estimation/acquisition.h"
#include "core/estimation/anchor_table.h"
#include "core/estimation/cv_ekf.h"
#include "core/estimation/filter_settings.h"
#include "core/estimation/height_range.h"
#include "core/estimation/range_gate.h"

namespace uwb::legacy {

// Gate-rejection run length, in gate_recovery_s windows, that triggers the persistent-rejection check.
inline constexpr int kPersistentRejectionWindows = 2;

struct RangeObservation {
  int64_t t_ns = 0;              // measurement time, ns
  uint16_t anchor_index = 0;     // index into the tracker's AnchorTable
  Scalar range_m = 0;            // measured range, metres (after TWR antenna-delay handling)
  // Received minus first-path power, dB; NaN when the diagnostics are unknown (no NLOS test).
  Scalar rx_minus_fp_db = Scalar(0) / Scalar(0);
};

enum class MeasurementResult : uint8_t {
  kFused = 0,
  kBuffered,             // no fix yet: kept for acquisition
  kRejectedGate,         // innovation test ratio > 1
  kRejectedNlos,         // rx - fp power above nlos_reject_db
  kRejectedImplausible,  // non-finite, negative beyond min_range_m, above max_range_m
  kRejectedStale,        // older than the filter time
  kUnknownAnchor,        // anchor_index not in the table
};

// Short lower-case name, e.g. "rejected_gate". Never null.
const char* MeasurementResultName(MeasurementResult r);

struct MeasurementStatus {
  int64_t t_ns = 0;
  uint16_t anchor_index = 0;
  MeasurementResult result = MeasurementResult::kBuffered;
  bool nlos_suspected = false;       // rx - fp power above nlos_inflate_db
  Scalar observation_m = 0;          // range after bias correction
  Scalar predicted_m = 0;            // predicted range before the update
  Scalar innovation_m = 0;           // observation - predicted
  Scalar innovation_variance_m2 = 0;
  Scalar measurement_sigma_m = 0;    // after NLOS inflation
  Scalar test_ratio = 0;             // innovation^2 / (gate_sigma^2 * innovation_variance)
};

enum TrackFlags : uint32_t {
  kTrackHasFix = 1u << 0,
  kTrackFixedHeight = 1u << 1,
  kTrackCoasting = 1u << 2,       // no fused measurement for coast_flag_s
  kTrackReacquired = 1u << 3,     // re-initialised by gate recovery or Reset() since the last fix
  kTrackGateRecovery = 1u << 4,   // everything rejected recently; recovery armed
};

struct TrackState {
  int64_t t_ns = 0;                           // time the state refers to
  Vector3 position = Vector3::Zero();         // metres
  Vector3 velocity = Vector3::Zero();         // m/s
  Matrix3 position_covariance = Matrix3::Zero();  // m^2 (z terms 0 in fixed-height mode)
  uint32_t flags = 0;                         // TrackFlags
};

// Counters since construction or the last Reset(). Each MeasurementStatus increments one.
struct TrackerCounters {
  uint32_t fused = 0;
  uint32_t buffered = 0;
  uint32_t rejected_gate = 0;
  uint32_t rejected_nlos = 0;
  uint32_t rejected_implausible = 0;
  uint32_t rejected_stale = 0;
  uint32_t unknown_anchor = 0;
  uint32_t acquisitions = 0;      // initial fixes and re-acquisitions
};

class TagTracker {
 public:
  // `anchors` is borrowed (must outlive this). `settings` must pass Validate(); if not, the tracker
  // uses the defaults and status() reports the problem.
  TagTracker(const AnchorTable* anchors, const FilterSettings& settings);

  // Replace the settings between measurements; the track is kept (except when `mode` or
  // `fixed_height_m` changes: then the track is Reset() and re-acquires). kInvalidArgument leaves the
  // old settings in place.
  Status Configure(const FilterSettings& settings);
  const FilterSettings& settings() const { return settings_; }
  const Status& status() const { return status_; }

  // Process one range. Never allocates. A measurement that arrives while there is no fix is buffered
  // and may trigger acquisition (the record then says kBuffered; counters().acquisitions counts the
  // fix). With a fix, every non-stale measurement first predicts the filter to its own t_ns. When the
  // predicted range is below kMinJacobianRange_m (tag estimate on the anchor) the range gradient is
  // undefined: the range is gated with innovation variance R + trace(P_pos) and, if it passes, is
  // recorded as fused without changing the state.
  // Sparse geometry: while fewer distinct anchors than can observe the position are heard within
  // 2 * init_window_s (3D: fewer than 3; fixed height: fewer than 2), ranges still correct the state
  // (they pull it onto the range sphere/circle) but do not shrink the covariance, and the motion model
  // is the decaying-velocity one: an EKF relinearised along an unobservable manifold otherwise gains
  // information it does not have and becomes confidently wrong. The covariance therefore grows (as a
  // coasting track's does) until enough anchors are heard again; then, once the position sigma
  // exceeds reacquire_sigma_m, the tracker re-acquires from multilateration if it can. Because the
  // anchors come back one at a time, the first returning ranges would shrink the covariance before
  // enough anchors for a multilateration fix are in the buffer (and can pull a drifted 3D track onto
  // the mirror solution of a ceiling-mounted layout); so re-acquisition stays armed for
  // gate_recovery_s after the sigma was last above reacquire_sigma_m, with the largest sigma of that
  // period as the limit; and for init_window_s after the geometry stops being sparse, ranges of an
  // armed, still uncertain track are only buffered (kBuffered) for that fix, not fused into the
  // wide prior (one range would throw the state across the room). The fix is solved from scratch (Multilaterate's own start and mirror check),
  // never seeded from the track.
  // Sparse gating: the covariance then overstates the uncertainty of the range to a heard anchor
  // (each update puts the estimate back on its sphere), so the gate caps the predicted-range variance
  // at (init_velocity_sigma_mps * dt)^2, dt = time since that anchor's previous range plus the length of
  // its current gate-rejection run (so a lagging track cannot lock itself out); otherwise a single gross
  // outlier throws the state across the room.
  // Height hold (3D): while sparse, z is kept within the range of heights the track had while the
  // geometry observed it (since the last fix; see height_range.h), by a state-only pseudo-measurement at the nearest end
  // of that range with variance range_sigma_m^2; without it z (and with it x, y along the range
  // circle) wanders freely along the unobserved direction.
  // Persistent rejection: when one anchor's ranges are gate-rejected continuously for
  // kPersistentRejectionWindows * gate_recovery_s while others fuse (so gate recovery never fires),
  // the tracker multilaterates over every anchor heard within init_window_s; if that fix uses all of
  // them, explains every range within gate_sigma of its sigma, and is inconsistent with the track
  // (distance^2 > gate_sigma^2 * (trace(P_track) + trace(P_fix))), the track is re-initialised from it.
  MeasurementStatus Update(const RangeObservation& obs);
  // Process `n` ranges in order; `statuses` may be null, else receives n records. Returns how many
  // were fused.
  size_t UpdateBatch(const RangeObservation* obs, size_t n, MeasurementStatus* statuses);

  bool has_fix() const;
  // The state at the time of the last processed measurement.
  TrackState state() const;
  // The state extrapolated (prediction only) to `t_ns`; does not change the tracker.
  TrackState PredictTo(int64_t t_ns) const;
  const TrackerCounters& counters() const { return counters_; }

  // Drop the fix and the acquisition buffer; the next ranges re-acquire.
  void Reset();

 private:
  bool fixed_height() const { return settings_.mode == FilterMode::kFixedHeight; }
  void Advance(int64_t t_ns);
  // `sparse_gate_cap_m2`: while sparse, the cap on the predicted-range variance used by the gate.
  void FuseRange(const Anchor& anchor, Scalar sparse_gate_cap_m2, MeasurementStatus* st);
  // Initialise from multilateration unless its position sigma is >= max_sigma_m.
  bool TryAcquire(int64_t t_ns, Scalar max_sigma_m);
  bool InitialiseFrom(const Acquisition& acq, int64_t t_ns);
  // Persistent-rejection check for `anchor_index`, called after each of its gate rejections.
  void OnPersistentRejection(uint16_t anchor_index, int64_t t_ns);
  bool ReacquireIfInconsistent(int64_t t_ns);  // see Update(): persistent rejection
  void HoldHeight();                          // see Update(): height hold while sparse
  void ClearRejectionRuns();
  size_t AnchorsHeard(int64_t t_ns) const;  // distinct anchors buffered within 2 * init_window_s
  Scalar PositionSigma() const;             // sqrt(trace(P_pos)), metres
  void DropFix();
  void Count(MeasurementResult r);

  const AnchorTable* anchors_;
  FilterSettings settings_;
  Status status_;
  TrackerCounters counters_;

  CvEkf<3> ekf3_;  // used in FilterMode::k3D
  CvEkf<2> ekf2_;  // used in FilterMode::kFixedHeight
  AcquisitionBuffer buffer_;
  GateState gate_;
  int64_t t_ns_ = 0;        // filter time: latest processed measurement
  bool have_time_ = false;  // t_ns_ is meaningful
  bool has_fix_ = false;
  bool sparse_ = false;      // too few anchors heard to observe the position (see Update())
  bool reacquired_ = false;  // set by Reset()/recovery/timeout, cleared by the first fusion after a fix
  // Re-acquisition armed until this time (see Update()), with this sigma limit.
  int64_t reacquire_until_ns_ = 0;
  Scalar reacquire_limit_m_ = 0;
  bool reacquire_armed_ = false;
  int64_t last_sparse_ns_ = 0;  // last range that found the geometry sparse
  HeightRange heights_;          // heights the track had while observable since the last fix (3D)
  // Per anchor: start of its current run of consecutive gate rejections, or kNoRejectionRun.
  std::array<int64_t, kMaxAnchors> rejected_since_ns_{};
};

}  // namespace uwb::legacy
