// TagTracker: the estimator every part of the system runs for one tag (tag firmware, gateway
// cross-check, `uwbctl replay --estimator ekf`).
//
// A written state machine (tracker_mode.h: acquiring, tracking, under-determined, coasting, lost,
// and the table of transitions) around one templated constant-velocity EKF (TrackFilter<3>, or
// TrackFilter<2> with the tag at a known height) fed by sequential scalar range updates, each
// predicted to its own timestamp. The update is robust: an asymmetric Huber weight on the normalised
// innovation (NLOS errors are long; module glitches go both ways), a chi-square gate with recovery,
// NLOS inflation/rejection from the diagnostics when present, the surveyed per-anchor bias plus an
// online one (anchor_error_model.h), per-anchor noise adapted from the innovations, and a
// correlation-time inflation so high ranging rates do not make it overconfident. A still tag is held
// (StillDetector); too few anchors never drag the estimate along a range circle; site bounds reject
// fixes outside the site and keep the track inside. Every measurement, fused or not, yields a
// MeasurementStatus record (in the spirit of PX4's aid-source status).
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
#include <limits>

#include "core/common/scalar.h"
#include "core/common/status.h"
#include "core/estimation/acquisition.h"
#include "core/estimation/anchor_error_model.h"
#include "core/estimation/anchor_table.h"
#include "core/estimation/filter_settings.h"
#include "core/estimation/height_range.h"
#include "core/estimation/range_gate.h"
#include "core/estimation/track_filter.h"
#include "core/estimation/tracker_mode.h"
#include "core/geometry/site_bounds.h"

namespace uwb {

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
  Scalar measurement_sigma_m = 0;    // after NLOS inflation, noise adaptation and correlation
  Scalar test_ratio = 0;             // innovation^2 / (gate_sigma^2 * innovation_variance)
  Scalar weight = 1;                 // robust weight of a fused range (1 = full, < 1 down-weighted)
  Scalar bias_m = 0;                 // online bias of the anchor subtracted from this range
};

enum TrackFlags : uint32_t {
  kTrackHasFix = 1u << 0,
  kTrackFixedHeight = 1u << 1,
  kTrackCoasting = 1u << 2,       // no fused measurement for coast_flag_s
  kTrackReacquired = 1u << 3,     // re-initialised by gate recovery or Reset() since the last fix
  kTrackGateRecovery = 1u << 4,   // everything rejected recently; recovery armed
  kTrackUnderDetermined = 1u << 5,  // too few anchors heard to observe the position
  kTrackStill = 1u << 6,          // the tag is held still (StillDetector)
};

struct TrackState {
  int64_t t_ns = 0;                           // time the state refers to
  Vector3 position = Vector3::Zero();         // metres
  Vector3 velocity = Vector3::Zero();         // m/s
  Matrix3 position_covariance = Matrix3::Zero();  // m^2 (z terms 0 in fixed-height mode)
  uint32_t flags = 0;                         // TrackFlags
  TrackerMode mode = TrackerMode::kAcquiring;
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
  uint32_t downweighted = 0;      // fused with a robust weight < 1 (also counted in `fused`)
  std::array<uint32_t, kTrackerTransitions> transitions{};  // by TrackerTransition
  // Counts one MeasurementStatus result (every estimator with these counters uses it).
  void Count(MeasurementResult r) {
    switch (r) {
      case MeasurementResult::kFused: ++fused; break;
      case MeasurementResult::kBuffered: ++buffered; break;
      case MeasurementResult::kRejectedGate: ++rejected_gate; break;
      case MeasurementResult::kRejectedNlos: ++rejected_nlos; break;
      case MeasurementResult::kRejectedImplausible: ++rejected_implausible; break;
      case MeasurementResult::kRejectedStale: ++rejected_stale; break;
      case MeasurementResult::kUnknownAnchor: ++unknown_anchor; break;
    }
  }
  // Share of gate decisions (fused + rejected_gate) that rejected: a healthy LOS site keeps this
  // well under 1 %.
  double gate_rejected_share() const {
    const uint32_t n = fused + rejected_gate;
    return n == 0 ? 0.0 : static_cast<double>(rejected_gate) / static_cast<double>(n);
  }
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
  // Site bounds (site_bounds.h); a default SiteBounds means none. kInvalidArgument (bounds kept) when
  // `bounds` fails Validate(). The track is kept and moved inside if it lies outside.
  Status SetBounds(const SiteBounds& bounds);
  const SiteBounds& bounds() const { return bounds_; }

  // Process one range. Never allocates. Time first passes (AdvanceTo). Then, by state:
  //  - acquiring / lost: the range is buffered (kBuffered) and an initial fix tried
  //    (AcquireInBounds); a lost track that found no fix within init_window_s of its first new
  //    range resumes from its held prior (kResumedFromPrior) and fuses the range;
  //  - tracking / under-determined / coasting: an uncertain track (position sigma above
  //    reacquire_sigma_m) is re-initialised from a more certain fix if one is available (the range is
  //    then kBuffered), and for init_window_s after enough anchors are heard again its ranges are only
  //    buffered for that fix (anchors come back one at a time; the first ones would collapse the
  //    wide prior, perhaps onto the mirror solution); otherwise the range is fused robustly (see the class comment), the state
  //    follows the number of anchors heard within 2 * init_window_s, and a run of gate rejections
  //    triggers recovery (kGateRecovery) or, for one anchor rejected for
  //    kPersistentRejectionWindows * gate_recovery_s while others fuse, a consistency check that
  //    re-initialises from a multilateration fix explaining every anchor.
  // Under-determined: the velocity along unobserved directions decays with
  // unobserved_velocity_decay_s (a still tag's is zero), the position covariance grows there
  // (hold_diffusion_m2ps while still), and in 3-D z is kept within the heights the track had while
  // observable (height_range.h).
  MeasurementStatus Update(const RangeObservation& obs);
  // Process `n` ranges in order; `statuses` may be null, else receives n records. Returns how many
  // were fused.
  size_t UpdateBatch(const RangeObservation* obs, size_t n, MeasurementStatus* statuses);
  // Let time pass to `t_ns` without a measurement (time-driven transitions: coasting, lost, prior
  // forgotten). Earlier times are ignored. Update() calls it first.
  void AdvanceTo(int64_t t_ns);

  // A fix is reported in tracking, under-determined and coasting (not acquiring, not lost).
  bool has_fix() const;
  TrackerMode mode() const { return mode_; }
  // The transition that led to the current state (kReset after construction).
  TrackerTransition last_transition() const { return last_transition_; }
  bool still() const { return still_.still; }
  // The online bias (metres) learnt for anchor `anchor_index` (0 when unknown).
  Scalar anchor_bias_m(uint16_t anchor_index) const;
  // The state at the time of the last processed measurement. In fixed-height mode it is reported
  // with the site's floor (if any) applied as a uniform prior (floor_prior.h): along a direction the track is unsure of
  // beyond the floor's extent there (a corridor's width, seen from anchors at its ends), the
  // estimate moves towards the middle of the floor and its variance shrinks to what the floor
  // allows. The running filter keeps its own estimate (the floor is not counted again at every range).
  TrackState state() const;
  // The state extrapolated (prediction only) to `t_ns`, reported as state() is; does not change the
  // tracker.
  TrackState PredictTo(int64_t t_ns) const;
  const TrackerCounters& counters() const { return counters_; }

  // Drop the fix, the prior and the acquisition buffer; the next ranges re-acquire.
  void Reset();

 private:
  bool fixed_height() const { return settings_.mode == FilterMode::kFixedHeight; }
  void Transition(TrackerTransition t, TrackerMode to);
  template <int D> TrackFilter<D>& filter();
  template <int D> const TrackFilter<D>& filter() const;
  template <int D> void AdvanceIn(int64_t t_ns);
  template <int D> void Predict(TrackFilter<D>& f, int64_t t0, int64_t t1, bool damp) const;
  template <int D> typename TrackFilter<D>::Mat ObservedDirections(const TrackFilter<D>& f, int64_t t_ns) const;
  template <int D> void UpdateIn(const Anchor& anchor, const RangeObservation& obs, MeasurementStatus* st);
  // `interval_s`: since this anchor's previous range; `share_s`: the time this range stands for in
  // the still statistics.
  template <int D>
  void FuseRange(const Anchor& anchor, bool enough_anchors, size_t heard, Scalar interval_s, Scalar share_s,
                 MeasurementStatus* st);
  // Initial fix into the filter; `max_sigma_m` limits its position sigma (re-acquisition).
  template <int D> bool TryAcquire(int64_t t_ns, Scalar max_sigma_m, TrackerTransition t);
  template <int D> bool ReacquireIfInconsistent(int64_t t_ns);
  template <int D> void OnPersistentRejection(uint16_t anchor_index, int64_t t_ns);
  template <int D> void OnMotionChange();
  // Starts the ballistic variance floor (kUnderDetermined, kLost) from the current state.
  template <int D> void StartDoubt();
  Scalar DoubtVariance(int64_t t_ns, Scalar diffusion_m2ps) const;
  void StartTrack(int64_t t_ns);
  void DropFix(TrackerTransition t);
  void ClearRejectionRuns();
  size_t AnchorsHeard(int64_t t_ns) const;  // distinct anchors buffered within 2 * init_window_s
  size_t AnchorsNeeded() const { return fixed_height() ? 2u : 3u; }
  Scalar PositionSigma() const;

  const AnchorTable* anchors_;
  FilterSettings settings_;
  Status status_;
  SiteBounds bounds_;
  Scalar bounds_cap_m2_ = Scalar(1e30);  // largest variance the unobserved-variance floor reaches
  TrackerCounters counters_;

  TrackerMode mode_ = TrackerMode::kAcquiring;
  TrackerTransition last_transition_ = TrackerTransition::kReset;
  TrackFilter<3> f3_;  // FilterMode::k3D
  TrackFilter<2> f2_;  // FilterMode::kFixedHeight
  AcquisitionBuffer buffer_;
  GateState gate_;
  StillDetector still_;
  int64_t t_ns_ = 0;        // filter time: latest processed measurement
  bool have_time_ = false;  // t_ns_ is meaningful
  // Since when enough anchors are heard (the minimum int64_t: not now).
  int64_t enough_since_ns_ = std::numeric_limits<int64_t>::min();
  bool have_lost_range_ = false;   // kLost: a range arrived since the track was lost, at:
  int64_t lost_first_range_ns_ = 0;
  bool reacquired_ = false;  // set by Reset()/recovery/re-initialisation, cleared by the next fusion
  // Entry into kUnderDetermined or kLost: time, per-axis position sigma and the speed the
  // variance floor of the directions nothing observes assumes (see Predict and AdvanceIn).
  int64_t doubt_since_ns_ = 0;
  Scalar doubt_sigma_m_ = 0;
  Scalar doubt_speed_mps_ = 0;
  HeightRange heights_;      // heights the track had while observable since the last fix (3-D)
  std::array<AnchorErrorModel, kMaxAnchors> errors_{};
  // Per anchor: start of its current run of consecutive gate rejections, or kNoRejectionRun.
  std::array<int64_t, kMaxAnchors> rejected_since_ns_{};
};

}  // namespace uwb
