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

  // kInvalidArgument (with a message naming the field) for a value out of its range.
  Status Validate() const;
};

}  // namespace uwb
