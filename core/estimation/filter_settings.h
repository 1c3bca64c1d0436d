// FilterSettings: every tunable of the tag tracker, each with a default that works on real DW3000
// logs at 5-10 Hz without tuning. The same struct is carried by ConfigPush (boards), the gateway
// config and `uwbctl replay --filter FILE.toml`.
#pragma once

#include <cstdint>

#include "core/common/scalar.h"
#include "core/common/status.h"

namespace uwb {

enum class FilterMode : uint8_t {
  k3D = 0,           // estimate x, y, z
  kFixedHeight = 1,  // estimate x, y; z is `fixed_height_m`
};

struct FilterSettings {
  FilterMode mode = FilterMode::k3D;
  Scalar fixed_height_m = 0;             // tag height in kFixedHeight mode, metres

  // Constant-velocity model driven by white-noise acceleration of this standard deviation, m/s^2
  // (continuous-time spectral density sigma^2, per axis). Walking people: about 1-2.
  Scalar accel_noise_mps2 = Scalar(1.5);
  // Standard deviation of a LOS range measurement, metres.
  Scalar range_sigma_m = Scalar(0.10);

  // Innovation gate: a measurement is rejected when innovation^2 > gate_sigma^2 * innovation_var,
  // i.e. test ratio > 1.
  Scalar gate_sigma = Scalar(3.5);
  // Gate recovery: when every measurement has been rejected for this long (seconds) while ranges
  // keep arriving, the tracker drops its fix and re-acquires from multilateration.
  Scalar gate_recovery_s = Scalar(1.0);

  // NLOS handling from received minus first-path power (dB): at or below `nlos_inflate_db` the
  // range is trusted; between that and `nlos_reject_db` its sigma is inflated linearly up to
  // `nlos_max_inflation` times; above `nlos_reject_db` it is rejected.
  Scalar nlos_inflate_db = Scalar(6.0);
  Scalar nlos_reject_db = Scalar(12.0);
  Scalar nlos_max_inflation = Scalar(4.0);

  // Subtract Anchor::range_bias_m from every range.
  bool use_anchor_bias = true;

  // Plausibility: ranges outside [min_range_m, max_range_m] are rejected before the gate.
  Scalar min_range_m = Scalar(-0.5);
  Scalar max_range_m = Scalar(200.0);

  // Acquisition: multilateration over the latest range of each anchor heard within this window.
  Scalar init_window_s = Scalar(0.5);
  // Largest RMS range residual accepted for an initial fix, metres.
  Scalar init_max_rms_m = Scalar(0.5);
  // Re-acquisition of an uncertain track: when sqrt(trace(position covariance)) exceeds this
  // (metres; after a long coast or a stretch with too few anchors) and a multilateration fix is
  // available, the tracker re-initialises from it instead of fusing into a wide prior.
  Scalar reacquire_sigma_m = Scalar(1.0);
  // Initial velocity standard deviation, m/s.
  Scalar init_velocity_sigma_mps = Scalar(1.0);

  // While no measurement is fused the velocity decays towards zero with this time constant
  // (seconds), so a coasting track does not run away; 0 disables.
  Scalar coast_velocity_decay_s = Scalar(2.0);
  // After this long (seconds) without a fused measurement the track is flagged as coasting.
  Scalar coast_flag_s = Scalar(0.5);
  // After this long (seconds) without a fused measurement the fix is dropped when the next range
  // arrives and the tracker re-acquires from multilateration (a track that coasted this long is
  // worth less than a fresh fix). Must be > 0.
  Scalar track_timeout_s = Scalar(3.0);

  // Robust update, on the normalised innovation r = innovation / sqrt(innovation variance): up to
  // huber_k_long (r > 0, range long: NLOS) or huber_k_short (r < 0) a range has full weight; beyond,
  // its variance is inflated by |r| / k (the Huber weight k / |r|), so one bad range moves the state
  // by a bounded amount; |r| > gate_sigma is rejected. NLOS errors are long, so the long side is
  // tighter. Both >= 0.5.
  Scalar huber_k_long = Scalar(1.5);
  Scalar huber_k_short = Scalar(2.5);
  // Online per-anchor range bias (the LOS antenna-delay offset, slow NLOS bias): learnt from the
  // post-fit residuals of an over-determined track with this time constant (seconds; 0 disables),
  // pulled back to 0 with bias_prior_s (seconds, > bias_learn_s) and kept in [bias_min_m, bias_max_m]
  // (a long bias may be large, a short one cannot).
  Scalar bias_learn_s = Scalar(10.0);
  Scalar bias_prior_s = Scalar(120.0);
  Scalar bias_min_m = Scalar(-0.3);
  Scalar bias_max_m = Scalar(1.5);
  // Adaptive measurement noise: per anchor, the mean squared normalised innovation over this time
  // constant (seconds; 0 disables) scales that anchor's sigma, by at most noise_max_scale (>= 1).
  Scalar noise_adapt_s = Scalar(5.0);
  Scalar noise_max_scale = Scalar(4.0);
  // Ranges of one anchor closer in time than this (seconds) are not independent (their error is
  // mostly the anchor's bias and the multipath of the moment): the variance of each is inflated by
  // correlation_time_s / interval, so 100 Hz ranging does not make the filter overconfident.
  Scalar correlation_time_s = Scalar(0.05);
  // Still detection (anchor_error_model.h, StillDetector): the tag counts as still once the ranges
  // of every anchor stayed steady (range-rate statistic) for still_time_s (seconds); it is moving
  // again when the range-rate or innovation statistic exceeds still_exit_nis. While still the motion
  // model is a hold: velocity decays within 0.2 s, acceleration noise still_accel_noise_mps2.
  Scalar still_time_s = Scalar(1.0);
  Scalar still_exit_nis = Scalar(4.0);
  Scalar still_accel_noise_mps2 = Scalar(0.05);
  // Under-determined (too few anchors to observe the position): the velocity along directions no
  // heard anchor observes decays with this time constant (seconds, > 0), and while the tag is held
  // still its position covariance grows by hold_diffusion_m2ps (m^2/s) so the doubt shows.
  Scalar unobserved_velocity_decay_s = Scalar(0.5);
  Scalar hold_diffusion_m2ps = Scalar(0.01);
  // Lost (no range fused for track_timeout_s): the last position is held as a prior whose variance
  // grows by lost_diffusion_m2ps (m^2/s) (and at the last speed, if moving); it is forgotten once its
  // sigma exceeds lost_max_sigma_m. An under-determined or coasting track whose position sigma
  // exceeds lost_max_sigma_m is dropped the same way (no fix is reported; the tracker re-acquires).
  Scalar lost_diffusion_m2ps = Scalar(0.05);
  Scalar lost_max_sigma_m = Scalar(3.0);
  // Site bounds (TagTracker::SetBounds): fixes farther outside than this (metres) are refused and a
  // track is kept within it.
  Scalar bounds_margin_m = Scalar(0.3);

  // kInvalidArgument (with a message naming the field) for a value out of its range.
  Status Validate() const;
};

}  // namespace uwb
