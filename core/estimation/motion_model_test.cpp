#include "core/estimation/motion_model.h"

#include <cmath>

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(MotionModel, ConstantVelocityClosedForm) {
  const AxisTransition t = ConstantVelocityTransition(Scalar(0.1), Scalar(1.5));
  const double q = 2.25;
  EXPECT_NEAR(t.f_pv, 0.1, 1e-7);
  EXPECT_EQ(t.f_vv, 1);
  EXPECT_NEAR(t.q_pp, q * 0.001 / 3, 1e-9);
  EXPECT_NEAR(t.q_pv, q * 0.01 / 2, 1e-9);
  EXPECT_NEAR(t.q_vv, q * 0.1, 1e-8);
}

// Integrates the noise kernels of the decaying-velocity model numerically (Simpson).
void NumericDecayingQ(double dt, double q, double tau, double* qpp, double* qpv, double* qvv) {
  const int n = 2000;
  const double h = dt / n;
  *qpp = *qpv = *qvv = 0;
  for (int i = 0; i <= n; ++i) {
    const double u = i * h;
    const double w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    const double gv = std::exp(-u / tau);
    const double gp = tau * (1 - gv);
    *qpp += w * gp * gp;
    *qpv += w * gp * gv;
    *qvv += w * gv * gv;
  }
  *qpp *= q * h / 3;
  *qpv *= q * h / 3;
  *qvv *= q * h / 3;
}

TEST(MotionModel, DecayingVelocityMatchesNumericIntegral) {
  for (double dt : {0.01, 0.09, 0.1, 0.11, 0.5, 3.0}) {  // both sides of the series switch (x = 0.05)
    const double tau = 2.0, sigma = 1.5, q = sigma * sigma;
    const AxisTransition t = DecayingVelocityTransition(Scalar(dt), Scalar(sigma), Scalar(tau));
    double qpp, qpv, qvv;
    NumericDecayingQ(dt, q, tau, &qpp, &qpv, &qvv);
    EXPECT_NEAR(t.f_vv, std::exp(-dt / tau), 1e-12) << dt;
    EXPECT_NEAR(t.f_pv, tau * (1 - std::exp(-dt / tau)), 1e-12) << dt;
    EXPECT_NEAR(t.q_pp / qpp, 1, 1e-6) << dt;
    EXPECT_NEAR(t.q_pv / qpv, 1, 1e-6) << dt;
    EXPECT_NEAR(t.q_vv / qvv, 1, 1e-6) << dt;
    EXPECT_GE(t.q_pp * t.q_vv - t.q_pv * t.q_pv, 0) << dt;  // PSD
  }
}

TEST(MotionModel, DecayingTendsToConstantVelocityForLongTau) {
  const AxisTransition d = DecayingVelocityTransition(Scalar(0.2), Scalar(1.0), Scalar(1e5));
  const AxisTransition c = ConstantVelocityTransition(Scalar(0.2), Scalar(1.0));
  EXPECT_NEAR(d.f_pv / c.f_pv, 1, 1e-5);
  EXPECT_NEAR(d.q_pp / c.q_pp, 1, 1e-5);
  EXPECT_NEAR(d.q_pv / c.q_pv, 1, 1e-5);
  EXPECT_NEAR(d.q_vv / c.q_vv, 1, 1e-5);
}

TEST(MotionModel, DecayingVelocityVarianceIsBounded) {
  // Steady state of the velocity variance: q tau / 2.
  const AxisTransition t = DecayingVelocityTransition(Scalar(100), Scalar(1.5), Scalar(2));
  EXPECT_NEAR(t.q_vv, 2.25 * 2 / 2, 1e-9);
  EXPECT_NEAR(t.f_vv, 0, 1e-12);
}

}  // namespace
}  // namespace uwb
