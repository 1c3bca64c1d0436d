#include "core/estimation/tag_tracker.h"

#include <cmath>
#include <limits>

#include "core/estimation/bounded_acquisition.h"
#include "core/estimation/nlos.h"

namespace uwb {

static_assert(sizeof(TagTracker) < 4096 || kMaxAnchors > 32, "TagTracker must stay under 4 KiB");

namespace {

constexpr Scalar kNoSigmaLimit = Scalar(1e30);
constexpr int64_t kNoRejectionRun = std::numeric_limits<int64_t>::min();
// While still, the velocity decays within this time constant (seconds): the hold model.
constexpr Scalar kStillVelocityDecayS = Scalar(0.2);
// Per-anchor biases are learnt only while the mean squared normalised innovation is below this.
constexpr Scalar kBiasLearnMaxNis = Scalar(1.5);
// ... and one range counts for at most this long (seconds) in the learning.
constexpr Scalar kBiasLearnMaxStepS = Scalar(0.1);

Scalar Seconds(int64_t dt_ns) { return static_cast<Scalar>(static_cast<double>(dt_ns) * 1e-9); }
int64_t Nanoseconds(Scalar s) { return static_cast<int64_t>(static_cast<double>(s) * 1e9); }

}  // namespace

const char* MeasurementResultName(MeasurementResult r) {
  switch (r) {
    case MeasurementResult::kFused: return "fused";
    case MeasurementResult::kBuffered: return "buffered";
    case MeasurementResult::kRejectedGate: return "rejected_gate";
    case MeasurementResult::kRejectedNlos: return "rejected_nlos";
    case MeasurementResult::kRejectedImplausible: return "rejected_implausible";
    case MeasurementResult::kRejectedStale: return "rejected_stale";
    case MeasurementResult::kUnknownAnchor: return "unknown_anchor";
  }
  return "unknown";
}

const char* TrackerModeName(TrackerMode m) {
  switch (m) {
    case TrackerMode::kAcquiring: return "acquiring";
    case TrackerMode::kTracking: return "tracking";
    case TrackerMode::kUnderDetermined: return "under_determined";
    case TrackerMode::kCoasting: return "coasting";
    case TrackerMode::kLost: return "lost";
  }
  return "unknown";
}

const char* TrackerTransitionName(TrackerTransition t) {
  switch (t) {
    case TrackerTransition::kAcquired: return "acquired";
    case TrackerTransition::kAcquiredByBounds: return "acquired_by_bounds";
    case TrackerTransition::kAnchorsLost: return "anchors_lost";
    case TrackerTransition::kAnchorsBack: return "anchors_back";
    case TrackerTransition::kSilence: return "silence";
    case TrackerTransition::kResumed: return "resumed";
    case TrackerTransition::kTimedOut: return "timed_out";
    case TrackerTransition::kResumedFromPrior: return "resumed_from_prior";
    case TrackerTransition::kReacquiredFromLost: return "reacquired_from_lost";
    case TrackerTransition::kPriorForgotten: return "prior_forgotten";
    case TrackerTransition::kReacquired: return "reacquired";
    case TrackerTransition::kGateRecovery: return "gate_recovery";
    case TrackerTransition::kTooUncertain: return "too_uncertain";
    case TrackerTransition::kReset: return "reset";
  }
  return "unknown";
}

TagTracker::TagTracker(const AnchorTable* anchors, const FilterSettings& settings)
    : anchors_(anchors), settings_(settings), status_(settings.Validate()) {
  if (!status_.ok()) settings_ = FilterSettings{};
  f2_.set_height_m(settings_.fixed_height_m);
  ClearRejectionRuns();
}

template <>
TrackFilter<2>& TagTracker::filter<2>() { return f2_; }
template <>
TrackFilter<3>& TagTracker::filter<3>() { return f3_; }
template <>
const TrackFilter<2>& TagTracker::filter<2>() const { return f2_; }
template <>
const TrackFilter<3>& TagTracker::filter<3>() const { return f3_; }

void TagTracker::ClearRejectionRuns() { rejected_since_ns_.fill(kNoRejectionRun); }

Status TagTracker::Configure(const FilterSettings& settings) {
  const Status s = settings.Validate();
  if (!s.ok()) return s;
  const bool geometry_changed =
      settings.mode != settings_.mode || settings.fixed_height_m != settings_.fixed_height_m;
  settings_ = settings;
  status_ = Status::Ok();
  if (geometry_changed) Reset();
  return Status::Ok();
}

Status TagTracker::SetBounds(const SiteBounds& bounds) {
  const Status s = bounds.Validate();
  if (!s.ok()) return s;
  bounds_ = bounds;
  // No position doubt exceeds the floor's extent (a sigma of half its diagonal covers it).
  bounds_cap_m2_ = kNoSigmaLimit;
  if (bounds_.has_floor()) {
    Vector2 lo = bounds_.vertices[0], hi = bounds_.vertices[0];
    for (size_t i = 1; i < bounds_.vertex_count; ++i) {
      lo = lo.cwiseMin(bounds_.vertices[i]);
      hi = hi.cwiseMax(bounds_.vertices[i]);
    }
    bounds_cap_m2_ = (hi - lo).squaredNorm() / 4;
  }
  if (has_fix() || mode_ == TrackerMode::kLost) {  // a lost track holds its prior
    if (fixed_height()) {
      f2_.KeepInside(bounds_, settings_.bounds_margin_m);
    } else {
      f3_.KeepInside(bounds_, settings_.bounds_margin_m);
    }
  }
  return Status::Ok();
}

void TagTracker::Transition(TrackerTransition t, TrackerMode to) {
  // Only the table's transitions happen (tracker_mode.h); the tests check every one.
  if (!TransitionAllowed(mode_, t, to)) {
    status_ = Status(StatusCode::kInternal, "tracker transition not in the table");
  }
  if ((to == TrackerMode::kUnderDetermined || to == TrackerMode::kLost) && mode_ != to) {
    // The variance floor of the unobserved directions grows from here (see Predict, AdvanceIn).
    if (fixed_height()) {
      StartDoubt<2>();
    } else {
      StartDoubt<3>();
    }
  }
  mode_ = to;
  last_transition_ = t;
  ++counters_.transitions[static_cast<size_t>(t)];
}

void TagTracker::DropFix(TrackerTransition t) {
  Transition(t, TrackerMode::kAcquiring);
  reacquired_ = true;
  heights_.Clear();
  still_.Clear();
  gate_ = GateState{};
  ClearRejectionRuns();
}

void TagTracker::Reset() {
  if (mode_ != TrackerMode::kAcquiring || last_transition_ != TrackerTransition::kReset) {
    Transition(TrackerTransition::kReset, TrackerMode::kAcquiring);
  }
  have_time_ = false;
  t_ns_ = 0;
  reacquired_ = true;
  heights_.Clear();
  still_.Clear();
  gate_ = GateState{};
  ClearRejectionRuns();
  buffer_.Clear();
  errors_ = {};
  f2_.set_height_m(settings_.fixed_height_m);
  counters_ = TrackerCounters{};
}

void TagTracker::StartTrack(int64_t t_ns) {
  gate_.Start(t_ns);
  enough_since_ns_ = kNoRejectionRun;
  heights_.Clear();
  still_.Clear();
  ClearRejectionRuns();
}

bool TagTracker::has_fix() const {
  return mode_ == TrackerMode::kTracking || mode_ == TrackerMode::kUnderDetermined ||
         mode_ == TrackerMode::kCoasting;
}

Scalar TagTracker::anchor_bias_m(uint16_t anchor_index) const {
  return anchor_index < kMaxAnchors ? errors_[anchor_index].bias_m : Scalar(0);
}

size_t TagTracker::AnchorsHeard(int64_t t_ns) const {
  size_t heard = 0;
  const int64_t window_ns = Nanoseconds(2 * settings_.init_window_s);
  for (uint16_t i = 0; i < anchors_->size(); ++i) {
    const AcquisitionBuffer::Entry& e = buffer_.at(i);
    heard += e.valid && t_ns - e.t_ns <= window_ns;
  }
  return heard;
}

Scalar TagTracker::PositionSigma() const {
  return fixed_height() ? f2_.PositionSigma() : f3_.PositionSigma();
}

// Projector onto the directions observed by the anchors heard within 2 * init_window_s before t_ns,
// at the current estimate.
template <int D>
typename TrackFilter<D>::Mat TagTracker::ObservedDirections(const TrackFilter<D>& f, int64_t t_ns) const {
  typename TrackFilter<D>::Vec g[kMaxAnchors];
  int n = 0;
  const int64_t window_ns = Nanoseconds(2 * settings_.init_window_s);
  const Vector3 p = f.SitePosition();
  for (uint16_t i = 0; i < anchors_->size(); ++i) {
    const AcquisitionBuffer::Entry& e = buffer_.at(i);
    if (!e.valid || t_ns - e.t_ns > window_ns) continue;
    const RangePrediction pred = PredictRange(p, anchors_->at(i).position);
    if (!pred.jacobian_valid) continue;
    g[n] = pred.gradient.template head<D>();
    const Scalar norm = g[n].norm();
    if (norm > Scalar(1e-3)) {
      g[n] /= norm;
      ++n;
    }
  }
  return TrackFilter<D>::ObservedProjector(g, n);
}

// Motion model by state over [t0, t1]: constant velocity while moving (damped along unobserved
// directions when under-determined and `damp`), the hold model while still, decaying velocity while
// coasting (switching at the coast start inside the step).
template <int D>
void TagTracker::Predict(TrackFilter<D>& f, int64_t t0, int64_t t1, bool damp) const {
  if (t1 <= t0) return;
  const Scalar dt = Seconds(t1 - t0);
  if (mode_ == TrackerMode::kLost) return;  // the prior is held (AdvanceIn grows its variance)
  const bool under = mode_ == TrackerMode::kUnderDetermined;
  if (still_.still) {
    f.PredictDecaying(dt, settings_.still_accel_noise_mps2, kStillVelocityDecayS);
    if (under || mode_ == TrackerMode::kCoasting) f.AddPositionVariance(settings_.hold_diffusion_m2ps * dt);
    return;
  }
  const bool decay = settings_.coast_velocity_decay_s > 0;
  const int64_t coast_start = gate_.last_fused_t_ns + Nanoseconds(settings_.coast_flag_s);
  const int64_t t_switch =
      !decay ? t1 : (mode_ == TrackerMode::kCoasting ? t0 : (coast_start < t0 ? t0 : (coast_start > t1 ? t1 : coast_start)));
  if (t_switch > t0) f.PredictConstantVelocity(Seconds(t_switch - t0), settings_.accel_noise_mps2);
  if (t1 > t_switch) {
    f.PredictDecaying(Seconds(t1 - t_switch), settings_.accel_noise_mps2, settings_.coast_velocity_decay_s);
  }
  if (under && damp) {
    const typename TrackFilter<D>::Mat observed = ObservedDirections<D>(f, t1);
    f.DampUnobservedVelocity(observed, std::exp(-dt / settings_.unobserved_velocity_decay_s));
    // The tag may have gone on at the speed it had when the anchors were lost (at least half the
    // initial velocity sigma): a ballistic floor, capped by the size of the site bounds if any.
    f.FloorUnobservedPositionVariance(observed, DoubtVariance(t1, 0));
  }
}

void TagTracker::AdvanceTo(int64_t t_ns) {
  if (have_time_ && t_ns < t_ns_) return;
  if (fixed_height()) {
    AdvanceIn<2>(t_ns);
  } else {
    AdvanceIn<3>(t_ns);
  }
}

template <int D>
void TagTracker::AdvanceIn(int64_t t_ns) {
  TrackFilter<D>& f = filter<D>();
  const int64_t t0 = have_time_ ? t_ns_ : t_ns;
  if (has_fix()) {
    const int64_t timeout_at = gate_.last_fused_t_ns + Nanoseconds(settings_.track_timeout_s);
    const int64_t coast_at = gate_.last_fused_t_ns + Nanoseconds(settings_.coast_flag_s);
    int64_t t = t0;
    if (mode_ != TrackerMode::kCoasting && t_ns > coast_at) {
      const int64_t at = coast_at > t ? coast_at : t;
      Predict<D>(f, t, at, true);
      t = at;
      Transition(TrackerTransition::kSilence, TrackerMode::kCoasting);
    }
    if (t_ns > timeout_at) {
      const int64_t at = timeout_at > t ? timeout_at : t;
      Predict<D>(f, t, at, true);
      t_ns_ = at;
      Transition(TrackerTransition::kTimedOut, TrackerMode::kLost);
      have_lost_range_ = false;
      f.ZeroVelocity(settings_.init_velocity_sigma_mps * settings_.init_velocity_sigma_mps);
      still_.Clear();
    } else {
      Predict<D>(f, t, t_ns, true);
    }
  }
  if ((mode_ == TrackerMode::kUnderDetermined || mode_ == TrackerMode::kCoasting) &&
      f.PositionSigma() > settings_.lost_max_sigma_m) {
    DropFix(TrackerTransition::kTooUncertain);
  }
  if (mode_ == TrackerMode::kLost) {
    // The held prior: the tag may have walked on at its last speed (a still tag only diffuses).
    f.FloorUnobservedPositionVariance(TrackFilter<D>::Mat::Zero(), DoubtVariance(t_ns, settings_.lost_diffusion_m2ps));
  }
  if (mode_ == TrackerMode::kLost && f.PositionSigma() > settings_.lost_max_sigma_m) {
    Transition(TrackerTransition::kPriorForgotten, TrackerMode::kAcquiring);
  }
  t_ns_ = t_ns;
  have_time_ = true;
}

template <int D>
bool TagTracker::TryAcquire(int64_t t_ns, Scalar max_sigma_m, TrackerTransition t) {
  const Result<BoundedAcquisition> acq = AcquireInBounds(buffer_, *anchors_, t_ns, settings_, bounds_);
  if (!acq.ok()) return false;
  const MultilaterationSolution& sol = acq->acquisition.solution;
  if (!(std::sqrt(sol.covariance.trace()) < max_sigma_m)) return false;
  // The ranges were taken over `time_span_s` by a tag that may move: widen the position covariance
  // by the distance a tag at init_velocity_sigma_mps covers in half that span.
  const Scalar motion = settings_.init_velocity_sigma_mps * acq->acquisition.time_span_s / 2;
  const Scalar v_var = settings_.init_velocity_sigma_mps * settings_.init_velocity_sigma_mps;
  TrackFilter<D> candidate;
  candidate.set_height_m(settings_.fixed_height_m);
  Vector3 p = sol.position;
  if (D == 2) p.z() = settings_.fixed_height_m;
  candidate.Initialise(p, sol.covariance + Matrix3::Identity() * (motion * motion), v_var);
  if (!candidate.IsFinite()) return false;
  filter<D>() = candidate;
  TrackerTransition applied = t;
  if (t == TrackerTransition::kAcquired && acq->by_bounds) applied = TrackerTransition::kAcquiredByBounds;
  Transition(applied, TrackerMode::kTracking);
  StartTrack(t_ns);
  if (t != TrackerTransition::kAcquired) reacquired_ = true;
  ++counters_.acquisitions;
  return true;
}

template <int D>
void TagTracker::OnPersistentRejection(uint16_t anchor_index, int64_t t_ns) {
  int64_t& since = rejected_since_ns_[anchor_index];
  if (since == kNoRejectionRun) {
    since = t_ns;
    return;
  }
  if (Seconds(t_ns - since) < Scalar(kPersistentRejectionWindows) * settings_.gate_recovery_s) return;
  since = t_ns;  // whatever the outcome, check this anchor again only after another full run
  ReacquireIfInconsistent<D>(t_ns);
}

template <int D>
bool TagTracker::ReacquireIfInconsistent(int64_t t_ns) {
  const Result<BoundedAcquisition> acq = AcquireInBounds(buffer_, *anchors_, t_ns, settings_, bounds_);
  if (!acq.ok()) return false;
  const MultilaterationSolution& sol = acq->acquisition.solution;
  // The fix must use, and explain, every anchor heard in the window (the same window Acquire uses).
  const int64_t window_ns = Nanoseconds(settings_.init_window_s);
  size_t in_window = 0;
  for (uint16_t i = 0; i < anchors_->size(); ++i) {
    const AcquisitionBuffer::Entry& e = buffer_.at(i);
    if (!e.valid || e.t_ns > t_ns || t_ns - e.t_ns > window_ns) continue;
    ++in_window;
    const Scalar residual = (sol.position - anchors_->at(i).position).norm() - e.range_m;
    if (!(std::abs(residual) <= settings_.gate_sigma * e.sigma_m)) return false;
  }
  if (acq->acquisition.anchors_used != in_window) return false;
  // ... and be statistically inconsistent with the track.
  const TrackFilter<D>& f = filter<D>();
  const Vector3 d = sol.position - f.SitePosition();
  const Scalar d2 = D == 2 ? d.template head<2>().squaredNorm() : d.squaredNorm();
  const Scalar g2 = settings_.gate_sigma * settings_.gate_sigma;
  if (!(d2 > g2 * (f.PositionSigma() * f.PositionSigma() + sol.covariance.trace()))) return false;
  return TryAcquire<D>(t_ns, kNoSigmaLimit, TrackerTransition::kReacquired);
}

template <int D>
void TagTracker::StartDoubt() {
  const TrackFilter<D>& f = filter<D>();
  doubt_since_ns_ = t_ns_;
  doubt_sigma_m_ = f.PositionSigma() / std::sqrt(Scalar(D));
  const Scalar min_speed = settings_.init_velocity_sigma_mps / 2;
  doubt_speed_mps_ = still_.still ? Scalar(0) : (f.Speed() > min_speed ? f.Speed() : min_speed);
}

// sigma0^2 + (speed t)^2 + diffusion t since the doubt started, capped by the bounds' size.
Scalar TagTracker::DoubtVariance(int64_t t_ns, Scalar diffusion_m2ps) const {
  const Scalar since = Seconds(t_ns - doubt_since_ns_);
  const Scalar spread = doubt_speed_mps_ * since;
  const Scalar v = doubt_sigma_m_ * doubt_sigma_m_ + spread * spread + diffusion_m2ps * since;
  return v < bounds_cap_m2_ ? v : bounds_cap_m2_;
}

template <int D>
void TagTracker::OnMotionChange() {
  TrackFilter<D>& f = filter<D>();
  if (still_.still) {
    // Stopped while under-determined: the unobserved-variance floor stops growing ballistically
    // (the hold diffusion goes on).
    if (mode_ == TrackerMode::kUnderDetermined) {
      const Scalar since = Seconds(t_ns_ - doubt_since_ns_);
      const Scalar spread = doubt_speed_mps_ * since;
      doubt_sigma_m_ = std::sqrt(doubt_sigma_m_ * doubt_sigma_m_ + spread * spread);
      doubt_since_ns_ = t_ns_;
      doubt_speed_mps_ = 0;
    }
    return;
  }
  // Motion starts: the hold model has made the velocity (and position) confident; open them up.
  f.WidenVelocity(settings_.init_velocity_sigma_mps * settings_.init_velocity_sigma_mps);
  f.AddPositionVariance(settings_.range_sigma_m * settings_.range_sigma_m);
}

template <int D>
void TagTracker::FuseRange(const Anchor& anchor, bool enough_anchors, size_t heard, Scalar interval_s,
                           Scalar share_s, MeasurementStatus* st) {
  TrackFilter<D>& f = filter<D>();
  AnchorErrorModel& err = errors_[st->anchor_index];
  const Scalar r_var = st->measurement_sigma_m * st->measurement_sigma_m;
  const typename TrackFilter<D>::RangeTerms terms = f.Range(anchor.position);
  st->predicted_m = terms.predicted_m;
  st->innovation_m = st->observation_m - terms.predicted_m;
  st->innovation_variance_m2 = terms.predicted_variance_m2 + r_var;
  st->test_ratio = GateTestRatio(st->innovation_m, st->innovation_variance_m2, settings_.gate_sigma);
  const Scalar r = st->innovation_m / std::sqrt(st->innovation_variance_m2);
  const Scalar dt_anchor = interval_s < 1 ? interval_s : Scalar(1);
  still_.OnInnovation(r * r, share_s, settings_);
  if (!(st->test_ratio <= 1)) {
    st->result = MeasurementResult::kRejectedGate;
    gate_.OnRejected(st->t_ns);
    if (gate_.RecoveryDue(st->t_ns, settings_.gate_recovery_s)) {
      DropFix(TrackerTransition::kGateRecovery);
      TryAcquire<D>(st->t_ns, kNoSigmaLimit, TrackerTransition::kAcquired);
    } else {
      OnPersistentRejection<D>(st->anchor_index, st->t_ns);
    }
    return;
  }
  if (terms.jacobian_valid) {
    // Asymmetric Huber: beyond k sigmas the innovation variance is scaled so the normalised
    // innovation is exactly k (bounded influence).
    const Scalar k = r > 0 ? settings_.huber_k_long : settings_.huber_k_short;
    Scalar s = st->innovation_variance_m2;
    Scalar rv = r_var;
    if (std::abs(r) > k) {
      st->weight = k / std::abs(r);
      s = st->innovation_variance_m2 / st->weight;
      rv = s - terms.predicted_variance_m2;
      ++counters_.downweighted;
    }
    if (mode_ == TrackerMode::kUnderDetermined) {
      const typename TrackFilter<D>::Mat observed = ObservedDirections<D>(f, st->t_ns);
      f.Fuse(terms, st->innovation_m, rv, s, &observed);
    } else {
      f.Fuse(terms, st->innovation_m, rv, s);
    }
    if (mode_ == TrackerMode::kTracking) {
      err.AdaptNoise(r * r, dt_anchor, settings_);
      // Biases are learnt only while the tag moves and the track fits its ranges: at one place a
      // residual cannot tell an anchor's bias from the geometry, only many places can (a still tag
      // would absorb its local residual), and while the track catches up after a jump the
      // residuals are its own error.
      if (heard > AnchorsNeeded() && st->weight == 1 && !still_.still && still_.nis < kBiasLearnMaxNis) {
        // Post-fit residual of the corrected range: what the position cannot explain.
        const Scalar post = st->observation_m - (f.SitePosition() - anchor.position).norm();
        // An anchor heard again after a gap learns at its usual pace, not in one step.
        err.LearnBias(post, dt_anchor < kBiasLearnMaxStepS ? dt_anchor : kBiasLearnMaxStepS, settings_);
      }
    }
  }
  st->result = MeasurementResult::kFused;
  gate_.OnFused(st->t_ns);
  reacquired_ = false;
  rejected_since_ns_[st->anchor_index] = kNoRejectionRun;
  f.KeepInside(bounds_, settings_.bounds_margin_m);
  if (D == 3) {
    if (!enough_anchors) {
      heights_.DiscardRecent();
      const HeightRange::Span& range = heights_.committed;
      if (range.valid) {
        const Scalar z = f.SitePosition().z();
        const Scalar target = z < range.lo ? range.lo : (z > range.hi ? range.hi : z);
        if (target != z) f.PullHeight(target, settings_.range_sigma_m * settings_.range_sigma_m);
      }
    } else {
      heights_.Observe(st->t_ns, f.SitePosition().z(), Nanoseconds(2 * settings_.init_window_s));
    }
  }
  if (still_.Evaluate(st->t_ns, settings_)) OnMotionChange<D>();
  if (gate_.RecoveryDue(st->t_ns, settings_.gate_recovery_s)) {
    DropFix(TrackerTransition::kGateRecovery);
    TryAcquire<D>(st->t_ns, kNoSigmaLimit, TrackerTransition::kAcquired);
    return;
  }
  if (!f.IsFinite()) {
    // Defensive: never publish a non-finite state.
    status_ = Status(StatusCode::kInternal, "filter state became non-finite; track dropped");
    DropFix(TrackerTransition::kGateRecovery);
  }
}

template <int D>
void TagTracker::UpdateIn(const Anchor& anchor, const RangeObservation& obs, MeasurementStatus* st) {
  AnchorErrorModel& err = errors_[obs.anchor_index];
  // Seconds since this anchor's previous (not NLOS-rejected) range; large for the first one.
  const AcquisitionBuffer::Entry& previous = buffer_.at(obs.anchor_index);
  const Scalar interval = previous.valid ? Seconds(obs.t_ns - previous.t_ns) : Scalar(1e3);
  st->bias_m = err.bias_m;
  st->observation_m = obs.range_m - (settings_.use_anchor_bias ? anchor.range_bias_m : Scalar(0)) - err.bias_m;
  const NlosAssessment nlos = AssessNlos(obs.rx_minus_fp_db, settings_);
  st->nlos_suspected = nlos.suspected;
  const Scalar inflation = AnchorErrorModel::CorrelationInflation(interval, settings_);
  st->measurement_sigma_m =
      settings_.range_sigma_m * nlos.sigma_scale * std::sqrt(err.noise_scale2 * inflation);
  if (nlos.reject) {
    st->result = MeasurementResult::kRejectedNlos;
    return;
  }
  buffer_.Record(obs.anchor_index, obs.t_ns, st->observation_m, settings_.range_sigma_m * nlos.sigma_scale);
  const size_t heard = AnchorsHeard(obs.t_ns);
  // The still statistics average over time with every anchor weighing the same, whatever the order
  // of the ranges within a round: each range stands for interval / (anchors heard) seconds.
  const Scalar share_s = (interval < 1 ? interval : Scalar(1)) / Scalar(heard > 0 ? heard : 1);
  still_.OnRangeRate(err.RangeRateStatistic(st->observation_m,
                                            settings_.range_sigma_m * nlos.sigma_scale * std::sqrt(err.noise_scale2),
                                            interval, settings_),
                     share_s, settings_);
  const bool enough = heard >= AnchorsNeeded();
  const TrackerMode geometry = enough ? TrackerMode::kTracking : TrackerMode::kUnderDetermined;

  switch (mode_) {
    case TrackerMode::kAcquiring:
      st->result = MeasurementResult::kBuffered;
      TryAcquire<D>(obs.t_ns, kNoSigmaLimit, TrackerTransition::kAcquired);
      return;
    case TrackerMode::kLost:
      // A fresh fix first: the ranges of init_window_s after the first one are only buffered.
      if (TryAcquire<D>(obs.t_ns, kNoSigmaLimit, TrackerTransition::kReacquiredFromLost)) {
        st->result = MeasurementResult::kBuffered;
        return;
      }
      if (!have_lost_range_) {
        have_lost_range_ = true;
        lost_first_range_ns_ = obs.t_ns;
      }
      if (Seconds(obs.t_ns - lost_first_range_ns_) < settings_.init_window_s) {
        st->result = MeasurementResult::kBuffered;
        return;
      }
      Transition(TrackerTransition::kResumedFromPrior, geometry);
      gate_.Start(obs.t_ns);
      reacquired_ = true;
      break;
    case TrackerMode::kTracking:
    case TrackerMode::kUnderDetermined:
    case TrackerMode::kCoasting: {
      const Scalar sigma = PositionSigma();
      if (!enough) {
        enough_since_ns_ = kNoRejectionRun;
      } else if (enough_since_ns_ == kNoRejectionRun) {
        enough_since_ns_ = obs.t_ns;
      }
      if (sigma > settings_.reacquire_sigma_m && enough) {
        if (TryAcquire<D>(obs.t_ns, sigma, TrackerTransition::kReacquired)) {
          st->result = MeasurementResult::kBuffered;  // used by the re-initialisation
          return;
        }
        // Anchors come back one at a time: the first two would collapse a wide prior (perhaps
        // onto the mirror solution) before a fix is possible, so an uncertain track only
        // buffers for init_window_s after the geometry became sufficient.
        if (Seconds(obs.t_ns - enough_since_ns_) < settings_.init_window_s) {
          st->result = MeasurementResult::kBuffered;
          return;
        }
      }
      if (mode_ == TrackerMode::kTracking && !enough) {
        Transition(TrackerTransition::kAnchorsLost, TrackerMode::kUnderDetermined);
      } else if (mode_ == TrackerMode::kUnderDetermined && enough) {
        Transition(TrackerTransition::kAnchorsBack, TrackerMode::kTracking);
      }
      break;
    }
  }
  const bool was_coasting = mode_ == TrackerMode::kCoasting;
  FuseRange<D>(anchor, enough, heard, interval, share_s, st);
  if (was_coasting && mode_ == TrackerMode::kCoasting && st->result == MeasurementResult::kFused) {
    Transition(TrackerTransition::kResumed, geometry);
  }
}

MeasurementStatus TagTracker::Update(const RangeObservation& obs) {
  MeasurementStatus st;
  st.t_ns = obs.t_ns;
  st.anchor_index = obs.anchor_index;
  if (anchors_ == nullptr || obs.anchor_index >= anchors_->size()) {
    st.result = MeasurementResult::kUnknownAnchor;
  } else if (have_time_ && obs.t_ns < t_ns_) {
    st.result = MeasurementResult::kRejectedStale;
  } else {
    AdvanceTo(obs.t_ns);
    const Anchor& anchor = anchors_->at(obs.anchor_index);
    if (!std::isfinite(obs.range_m) || obs.range_m < settings_.min_range_m || obs.range_m > settings_.max_range_m) {
      st.result = MeasurementResult::kRejectedImplausible;
      st.observation_m = obs.range_m;
    } else if (fixed_height()) {
      UpdateIn<2>(anchor, obs, &st);
    } else {
      UpdateIn<3>(anchor, obs, &st);
    }
  }
  counters_.Count(st.result);
  return st;
}

size_t TagTracker::UpdateBatch(const RangeObservation* obs, size_t n, MeasurementStatus* statuses) {
  size_t fused = 0;
  for (size_t i = 0; i < n; ++i) {
    const MeasurementStatus st = Update(obs[i]);
    if (st.result == MeasurementResult::kFused) ++fused;
    if (statuses != nullptr) statuses[i] = st;
  }
  return fused;
}

TrackState TagTracker::state() const { return PredictTo(t_ns_); }

TrackState TagTracker::PredictTo(int64_t t_ns) const {
  TrackState out;
  out.t_ns = t_ns < t_ns_ ? t_ns_ : t_ns;
  out.mode = mode_;
  if (fixed_height()) out.flags |= kTrackFixedHeight;
  if (reacquired_) out.flags |= kTrackReacquired;
  if (gate_.RecoveryArmed()) out.flags |= kTrackGateRecovery;
  if (!has_fix()) return out;
  out.flags |= kTrackHasFix;
  if (mode_ == TrackerMode::kCoasting || Seconds(out.t_ns - gate_.last_fused_t_ns) > settings_.coast_flag_s) {
    out.flags |= kTrackCoasting;
  }
  if (mode_ == TrackerMode::kUnderDetermined) out.flags |= kTrackUnderDetermined;
  if (still_.still) out.flags |= kTrackStill;
  if (fixed_height()) {
    TrackFilter<2> f = f2_;
    Predict<2>(f, t_ns_, out.t_ns, false);
    f.TruncateToFloor(bounds_);  // the reported estimate uses the floor as a prior
    out.position = f.SitePosition();
    out.velocity = f.SiteVelocity();
    out.position_covariance = f.SitePositionCovariance();
  } else {
    TrackFilter<3> f = f3_;
    Predict<3>(f, t_ns_, out.t_ns, false);
    // No floor prior in 3-D: on paper-grid (a tag on the floor's edge, 1 m jumps) it made the
    // per-point sigma worse (up to 0.5 m at some points, accuracy_bench, 6 seeds); not understood yet.
    out.position = f.SitePosition();
    out.velocity = f.SiteVelocity();
    out.position_covariance = f.SitePositionCovariance();
  }
  return out;
}

}  // namespace uwb
