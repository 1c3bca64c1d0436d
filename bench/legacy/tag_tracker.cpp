// FROZEN BASELINE: core/estimation/tag_tracker.cpp as of commit 57c32b1 (see tag_tracker.h here).
#include "bench/legacy/tag_tracker.h"

#include <cmath>
#include <limits>

#include "core/estimation/motion_model.h"
#include "core/estimation/nlos.h"
#include "core/estimation/range_model.h"

namespace uwb::legacy {

static_assert(sizeof(TagTracker) < 4096 || kMaxAnchors > 32, "TagTracker must stay under 4 KiB");

namespace {

constexpr Scalar kNoSigmaLimit = Scalar(1e30);
constexpr int64_t kNoRejectionRun = std::numeric_limits<int64_t>::min();

Scalar Seconds(int64_t dt_ns) { return static_cast<Scalar>(static_cast<double>(dt_ns) * 1e-9); }
int64_t Nanoseconds(Scalar s) { return static_cast<int64_t>(static_cast<double>(s) * 1e9); }

// Predict `ekf` from t0 to t1: constant velocity while fused recently, decaying velocity once the track
// has coasted for coast_flag_s (the switch may fall inside the step).
template <int D>
void PredictEkf(CvEkf<D>& ekf, int64_t t0, int64_t t1, int64_t last_fused, const FilterSettings& s,
                bool sparse = false) {
  if (t1 <= t0) return;
  const bool decay = s.coast_velocity_decay_s > 0;
  const int64_t coast_start = sparse ? t0 : last_fused + Nanoseconds(s.coast_flag_s);
  const int64_t t_switch = decay ? (coast_start < t0 ? t0 : (coast_start > t1 ? t1 : coast_start)) : t1;
  if (t_switch > t0) ekf.Predict(ConstantVelocityTransition(Seconds(t_switch - t0), s.accel_noise_mps2));
  if (t1 > t_switch) {
    ekf.Predict(DecayingVelocityTransition(Seconds(t1 - t_switch), s.accel_noise_mps2, s.coast_velocity_decay_s));
  }
}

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

TagTracker::TagTracker(const AnchorTable* anchors, const FilterSettings& settings)
    : anchors_(anchors), settings_(settings), status_(settings.Validate()) {
  if (!status_.ok()) settings_ = FilterSettings{};
  ClearRejectionRuns();
}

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

void TagTracker::Count(MeasurementResult r) {
  switch (r) {
    case MeasurementResult::kFused: ++counters_.fused; break;
    case MeasurementResult::kBuffered: ++counters_.buffered; break;
    case MeasurementResult::kRejectedGate: ++counters_.rejected_gate; break;
    case MeasurementResult::kRejectedNlos: ++counters_.rejected_nlos; break;
    case MeasurementResult::kRejectedImplausible: ++counters_.rejected_implausible; break;
    case MeasurementResult::kRejectedStale: ++counters_.rejected_stale; break;
    case MeasurementResult::kUnknownAnchor: ++counters_.unknown_anchor; break;
  }
}

void TagTracker::DropFix() {
  has_fix_ = false;
  reacquired_ = true;
  reacquire_armed_ = false;
  heights_.Clear();
  gate_ = GateState{};
  ClearRejectionRuns();
}

void TagTracker::Reset() {
  has_fix_ = false;
  sparse_ = false;
  have_time_ = false;
  t_ns_ = 0;
  reacquired_ = true;
  reacquire_armed_ = false;
  heights_.Clear();
  gate_ = GateState{};
  ClearRejectionRuns();
  buffer_.Clear();
  counters_ = TrackerCounters{};
}

void TagTracker::Advance(int64_t t_ns) {
  if (has_fix_) {
    if (Seconds(t_ns - gate_.last_fused_t_ns) > settings_.track_timeout_s) {
      DropFix();
    } else if (fixed_height()) {
      PredictEkf(ekf2_, t_ns_, t_ns, gate_.last_fused_t_ns, settings_, sparse_);
    } else {
      PredictEkf(ekf3_, t_ns_, t_ns, gate_.last_fused_t_ns, settings_, sparse_);
    }
  }
  t_ns_ = t_ns;
  have_time_ = true;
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
  return std::sqrt(fixed_height() ? ekf2_.position_variance_trace() : ekf3_.position_variance_trace());
}

bool TagTracker::TryAcquire(int64_t t_ns, Scalar max_sigma_m) {
  const Result<Acquisition> acq = Acquire(buffer_, *anchors_, t_ns, settings_);
  if (!acq.ok()) return false;
  if (!(std::sqrt(acq->solution.covariance.trace()) < max_sigma_m)) return false;
  return InitialiseFrom(acq.value(), t_ns);
}

bool TagTracker::InitialiseFrom(const Acquisition& acq, int64_t t_ns) {
  const MultilaterationSolution& sol = acq.solution;
  // The ranges were taken over `time_span_s` by a tag that may move: widen the position covariance
  // by the distance a tag at init_velocity_sigma_mps covers in half that span.
  const Scalar motion = settings_.init_velocity_sigma_mps * acq.time_span_s / 2;
  const Scalar v_var = settings_.init_velocity_sigma_mps * settings_.init_velocity_sigma_mps;
  if (fixed_height()) {
    const Matrix2 cov = sol.covariance.topLeftCorner<2, 2>() + Matrix2::Identity() * (motion * motion);
    ekf2_.Initialise(sol.position.head<2>(), Vector2::Zero(), cov, v_var);
  } else {
    const Matrix3 cov = sol.covariance + Matrix3::Identity() * (motion * motion);
    ekf3_.Initialise(sol.position, Vector3::Zero(), cov, v_var);
  }
  has_fix_ = fixed_height() ? ekf2_.IsFinite() : ekf3_.IsFinite();
  if (!has_fix_) return false;
  gate_.Start(t_ns);
  reacquire_armed_ = false;
  heights_.Clear();
  ClearRejectionRuns();
  ++counters_.acquisitions;
  return true;
}

void TagTracker::OnPersistentRejection(uint16_t anchor_index, int64_t t_ns) {
  int64_t& since = rejected_since_ns_[anchor_index];
  if (since == kNoRejectionRun) {
    since = t_ns;
    return;
  }
  if (Seconds(t_ns - since) < Scalar(kPersistentRejectionWindows) * settings_.gate_recovery_s) return;
  since = t_ns;  // whatever the outcome, check this anchor again only after another full run
  if (ReacquireIfInconsistent(t_ns)) reacquired_ = true;
}

bool TagTracker::ReacquireIfInconsistent(int64_t t_ns) {
  const Result<Acquisition> acq = Acquire(buffer_, *anchors_, t_ns, settings_);
  if (!acq.ok()) return false;
  const MultilaterationSolution& sol = acq->solution;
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
  if (acq->anchors_used != in_window) return false;
  // ... and be statistically inconsistent with the track.
  Scalar d2 = 0;
  Scalar p_trace = 0;
  if (fixed_height()) {
    d2 = (sol.position.head<2>() - ekf2_.position()).squaredNorm();
    p_trace = ekf2_.position_variance_trace();
  } else {
    d2 = (sol.position - ekf3_.position()).squaredNorm();
    p_trace = ekf3_.position_variance_trace();
  }
  const Scalar g2 = settings_.gate_sigma * settings_.gate_sigma;
  if (!(d2 > g2 * (p_trace + sol.covariance.trace()))) return false;
  return InitialiseFrom(acq.value(), t_ns);
}

void TagTracker::HoldHeight() {
  heights_.DiscardRecent();
  const HeightRange::Span& range = heights_.committed;
  if (fixed_height() || !range.valid) return;
  const Scalar z = ekf3_.position().z();
  const Scalar target = z < range.lo ? range.lo : (z > range.hi ? range.hi : z);
  if (target == z) return;
  const Vector3 h(0, 0, 1);
  const Scalar r_var = settings_.range_sigma_m * settings_.range_sigma_m;
  ekf3_.FuseScalar(h, target - z, r_var, ekf3_.InnovationVariance(h, r_var), /*update_covariance=*/false);
}

void TagTracker::FuseRange(const Anchor& anchor, Scalar sparse_gate_cap_m2, MeasurementStatus* st) {
  const Scalar r_var = st->measurement_sigma_m * st->measurement_sigma_m;
  Vector3 p;
  if (fixed_height()) {
    p << ekf2_.position(), settings_.fixed_height_m;
  } else {
    p = ekf3_.position();
  }
  const RangePrediction pred = PredictRange(p, anchor.position);
  st->predicted_m = pred.range_m;
  st->innovation_m = st->observation_m - pred.range_m;
  if (pred.jacobian_valid) {
    st->innovation_variance_m2 = fixed_height() ? ekf2_.InnovationVariance(pred.gradient.head<2>(), r_var)
                                                : ekf3_.InnovationVariance(pred.gradient, r_var);
  } else {
    // |p - a| is 1-Lipschitz in p: var(predicted range) <= trace(P_pos).
    st->innovation_variance_m2 =
        r_var + (fixed_height() ? ekf2_.position_variance_trace() : ekf3_.position_variance_trace());
  }
  // Sparse: the state-only updates keep the estimate on each heard anchor's range sphere, so the
  // covariance (which only grows) overstates how far the next range of that anchor can move.
  const Scalar gate_variance =
      sparse_ && st->innovation_variance_m2 - r_var > sparse_gate_cap_m2 ? r_var + sparse_gate_cap_m2
                                                                          : st->innovation_variance_m2;
  st->test_ratio = GateTestRatio(st->innovation_m, gate_variance, settings_.gate_sigma);
  if (!(st->test_ratio <= 1)) {
    st->result = MeasurementResult::kRejectedGate;
    gate_.OnRejected(st->t_ns);
    if (gate_.RecoveryDue(st->t_ns, settings_.gate_recovery_s)) {
      DropFix();
      TryAcquire(st->t_ns, kNoSigmaLimit);
    } else {
      OnPersistentRejection(st->anchor_index, st->t_ns);
    }
    return;
  }
  if (pred.jacobian_valid) {
    if (fixed_height()) {
      ekf2_.FuseScalar(pred.gradient.head<2>(), st->innovation_m, r_var, st->innovation_variance_m2,
                       /*update_covariance=*/!sparse_);
    } else {
      ekf3_.FuseScalar(pred.gradient, st->innovation_m, r_var, st->innovation_variance_m2,
                       /*update_covariance=*/!sparse_);
    }
  }
  st->result = MeasurementResult::kFused;
  gate_.OnFused(st->t_ns);
  reacquired_ = false;
  rejected_since_ns_[st->anchor_index] = kNoRejectionRun;
  if (!fixed_height()) {
    if (sparse_) {
      HoldHeight();
    } else {
      heights_.Observe(st->t_ns, ekf3_.position().z(), Nanoseconds(2 * settings_.init_window_s));
    }
  }
  if (gate_.RecoveryDue(st->t_ns, settings_.gate_recovery_s)) {
    DropFix();
    TryAcquire(st->t_ns, kNoSigmaLimit);
    return;
  }
  if (!(fixed_height() ? ekf2_.IsFinite() : ekf3_.IsFinite())) {
    // Defensive: never publish a non-finite state.
    status_ = Status(StatusCode::kInternal, "filter state became non-finite; track dropped");
    DropFix();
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
    Advance(obs.t_ns);
    const Anchor& anchor = anchors_->at(obs.anchor_index);
    if (!std::isfinite(obs.range_m) || obs.range_m < settings_.min_range_m || obs.range_m > settings_.max_range_m) {
      st.result = MeasurementResult::kRejectedImplausible;
      st.observation_m = obs.range_m;
    } else {
      st.observation_m = obs.range_m - (settings_.use_anchor_bias ? anchor.range_bias_m : Scalar(0));
      const NlosAssessment nlos = AssessNlos(obs.rx_minus_fp_db, settings_);
      st.nlos_suspected = nlos.suspected;
      st.measurement_sigma_m = settings_.range_sigma_m * nlos.sigma_scale;
      if (nlos.reject) {
        st.result = MeasurementResult::kRejectedNlos;
      } else {
        const AcquisitionBuffer::Entry previous = buffer_.at(obs.anchor_index);
        // Time this anchor's range has had to move since it last fitted the track.
        const int64_t run_start = rejected_since_ns_[obs.anchor_index];
        const int64_t since_ns = (obs.t_ns - previous.t_ns) + (run_start == kNoRejectionRun ? 0 : obs.t_ns - run_start);
        const Scalar moved = previous.valid ? settings_.init_velocity_sigma_mps * Seconds(since_ns) : kNoSigmaLimit;
        buffer_.Record(obs.anchor_index, obs.t_ns, st.observation_m, st.measurement_sigma_m);
        sparse_ = AnchorsHeard(obs.t_ns) < (fixed_height() ? 2u : 3u);
        if (has_fix_) {
          const Scalar sigma = PositionSigma();
          if (sigma > settings_.reacquire_sigma_m) {
            reacquire_limit_m_ = reacquire_armed_ && reacquire_limit_m_ > sigma ? reacquire_limit_m_ : sigma;
            reacquire_until_ns_ = obs.t_ns + Nanoseconds(settings_.gate_recovery_s);
            reacquire_armed_ = true;
          } else if (reacquire_armed_ && obs.t_ns > reacquire_until_ns_) {
            reacquire_armed_ = false;
          }
        }
        if (sparse_) last_sparse_ns_ = obs.t_ns;
        if (has_fix_ && reacquire_armed_ && TryAcquire(obs.t_ns, reacquire_limit_m_)) {
          st.result = MeasurementResult::kBuffered;  // used by the re-acquisition
        } else if (has_fix_ && reacquire_armed_ && !sparse_ &&
                   obs.t_ns - last_sparse_ns_ <= Nanoseconds(settings_.init_window_s)) {
          st.result = MeasurementResult::kBuffered;  // held for the re-acquisition (see Update())
        } else if (has_fix_) {
          FuseRange(anchor, moved * moved, &st);
        } else {
          st.result = MeasurementResult::kBuffered;
          TryAcquire(obs.t_ns, kNoSigmaLimit);
        }
      }
    }
  }
  Count(st.result);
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

bool TagTracker::has_fix() const { return has_fix_; }

TrackState TagTracker::state() const { return PredictTo(t_ns_); }

TrackState TagTracker::PredictTo(int64_t t_ns) const {
  TrackState out;
  out.t_ns = t_ns < t_ns_ ? t_ns_ : t_ns;
  if (fixed_height()) out.flags |= kTrackFixedHeight;
  if (reacquired_) out.flags |= kTrackReacquired;
  if (gate_.RecoveryArmed()) out.flags |= kTrackGateRecovery;
  if (!has_fix_) return out;
  out.flags |= kTrackHasFix;
  if (Seconds(out.t_ns - gate_.last_fused_t_ns) > settings_.coast_flag_s) out.flags |= kTrackCoasting;
  if (fixed_height()) {
    CvEkf<2> e = ekf2_;
    PredictEkf(e, t_ns_, out.t_ns, gate_.last_fused_t_ns, settings_, sparse_);
    out.position << e.position(), settings_.fixed_height_m;
    out.velocity << e.velocity(), 0;
    out.position_covariance.topLeftCorner<2, 2>() = e.position_covariance();
  } else {
    CvEkf<3> e = ekf3_;
    PredictEkf(e, t_ns_, out.t_ns, gate_.last_fused_t_ns, settings_, sparse_);
    out.position = e.position();
    out.velocity = e.velocity();
    out.position_covariance = e.position_covariance();
  }
  return out;
}

}  // namespace uwb::legacy
