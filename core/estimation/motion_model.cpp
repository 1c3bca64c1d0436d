#include "core/estimation/motion_model.h"

#include <cmath>

namespace uwb {

AxisTransition ConstantVelocityTransition(Scalar dt_s, Scalar accel_noise_mps2) {
  const Scalar q = accel_noise_mps2 * accel_noise_mps2;
  const Scalar dt2 = dt_s * dt_s;
  AxisTransition t;
  t.f_pv = dt_s;
  t.f_vv = 1;
  t.q_pp = q * dt2 * dt_s / 3;
  t.q_pv = q * dt2 / 2;
  t.q_vv = q * dt_s;
  return t;
}

AxisTransition DecayingVelocityTransition(Scalar dt_s, Scalar accel_noise_mps2, Scalar tau_s) {
  const Scalar q = accel_noise_mps2 * accel_noise_mps2;
  const Scalar x = dt_s / tau_s;
  const Scalar one_minus_a = -std::expm1(-x);          // 1 - e^{-dt/tau}
  const Scalar one_minus_a2 = -std::expm1(-2 * x);     // 1 - e^{-2 dt/tau}
  AxisTransition t;
  t.f_vv = 1 - one_minus_a;
  t.f_pv = tau_s * one_minus_a;
  t.q_vv = q * tau_s / 2 * one_minus_a2;
  t.q_pv = q * tau_s * tau_s / 2 * one_minus_a * one_minus_a;
  if (x < Scalar(0.05)) {
    // dt - 2 tau (1-a) + tau/2 (1-a^2) cancels badly for small x: use its series
    // dt^3/3 (1 - 3x/4 + 7x^2/20 - x^3/8 + 31x^4/840 - ...), relative error below 1e-6 here.
    const Scalar series = 1 + x * (Scalar(-0.75) + x * (Scalar(0.35) + x * (Scalar(-0.125) + x * Scalar(31.0 / 840))));
    t.q_pp = q * dt_s * dt_s * dt_s / 3 * series;
  } else {
    t.q_pp = q * tau_s * tau_s * (dt_s - 2 * tau_s * one_minus_a + tau_s / 2 * one_minus_a2);
  }
  return t;
}

}  // namespace uwb
