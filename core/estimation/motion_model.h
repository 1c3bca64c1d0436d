// Per-axis discrete transition and process noise of the tag's motion models.
//
// Each axis has the state [p, v] (metres, m/s). Two continuous-time models, both driven by white
// acceleration noise of spectral density q = sigma_a^2 (m^2/s^3):
//   constant velocity (CV):  dp = v dt,  dv = w dt
//   decaying velocity (integrated Ornstein-Uhlenbeck, time constant tau):  dv = -v/tau dt + w dt
// Over a step dt the discrete model is  [p; v] <- [1 f_pv; 0 f_vv] [p; v] + noise,  noise covariance
// [[q_pp, q_pv], [q_pv, q_vv]], exact (not Euler) for both models. The tracker uses CV while it
// fuses ranges and the decaying model while it coasts. Pure functions; thread-safe; no heap.
#pragma once

#include "core/common/scalar.h"

namespace uwb {

struct AxisTransition {
  Scalar f_pv = 0;  // d p_next / d v, seconds
  Scalar f_vv = 1;  // d v_next / d v
  Scalar q_pp = 0;  // m^2
  Scalar q_pv = 0;  // m^2/s
  Scalar q_vv = 0;  // m^2/s^2
};

// REQUIRES: dt_s >= 0, accel_noise_mps2 >= 0.
AxisTransition ConstantVelocityTransition(Scalar dt_s, Scalar accel_noise_mps2);
// REQUIRES: dt_s >= 0, accel_noise_mps2 >= 0, tau_s > 0.
AxisTransition DecayingVelocityTransition(Scalar dt_s, Scalar accel_noise_mps2, Scalar tau_s);

}  // namespace uwb
