#include "core/estimation/cv_ekf.h"

#include <random>

#include <Eigen/Eigenvalues>

#include <gtest/gtest.h>

#include "core/estimation/range_gate.h"
#include "core/estimation/range_model.h"

namespace uwb {
namespace {

using Ekf2 = CvEkf<2>;
using Ekf3 = CvEkf<3>;

// Hand-computed single range update: tag at (3, 4), anchor at the origin (same height),
// P = diag(0.04, 0.09, 0.25, 0.25), R = 0.01, measured 5.2 m.
TEST(CvEkf, AnalyticSingleRangeUpdate) {
  Ekf2 ekf;
  Ekf2::StateMatrix P = Ekf2::StateMatrix::Zero();
  P.diagonal() << Scalar(0.04), Scalar(0.09), Scalar(0.25), Scalar(0.25);
  ekf.Set(Ekf2::StateVector(3, 4, 0, 0), P);
  const RangePrediction pred = PredictRange(Vector3(3, 4, 0), Vector3::Zero());
  const Vector2 h = pred.gradient.head<2>();
  const Scalar innovation = Scalar(5.2) - pred.range_m;
  const Scalar S = ekf.InnovationVariance(h, Scalar(0.01));
  EXPECT_NEAR(innovation, 0.2, 1e-6);
  EXPECT_NEAR(S, 0.36 * 0.04 + 0.64 * 0.09 + 0.01, 1e-7);  // 0.082
  EXPECT_NEAR(GateTestRatio(innovation, S, Scalar(3.5)), 0.04 / (12.25 * 0.082), 1e-6);
  ekf.FuseScalar(h, innovation, Scalar(0.01), S);
  // K = (0.024, 0.072, 0, 0) / 0.082
  EXPECT_NEAR(ekf.x()[0], 3 + 0.2 * 0.024 / 0.082, 1e-6);
  EXPECT_NEAR(ekf.x()[1], 4 + 0.2 * 0.072 / 0.082, 1e-6);
  EXPECT_NEAR(ekf.x()[2], 0, 1e-9);
  EXPECT_NEAR(ekf.P()(0, 0), 0.04 - 0.024 * 0.024 / 0.082, 1e-7);
  EXPECT_NEAR(ekf.P()(1, 1), 0.09 - 0.072 * 0.072 / 0.082, 1e-7);
  EXPECT_NEAR(ekf.P()(0, 1), -0.024 * 0.072 / 0.082, 1e-7);
  EXPECT_NEAR(ekf.P()(2, 2), 0.25, 1e-7);
  // The posterior innovation variance along h shrinks to R * HPH / (HPH + R).
  const Scalar hph = 0.072;
  EXPECT_NEAR(ekf.InnovationVariance(h, 0), hph * 0.01 / (hph + 0.01), 1e-6);
}

Ekf3::StateMatrix RandomSpd(std::mt19937* rng) {
  std::normal_distribution<double> g;
  Eigen::Matrix<double, 6, 6> A;
  for (int i = 0; i < 36; ++i) A(i) = g(*rng);
  const Eigen::Matrix<double, 6, 6> P = A * A.transpose() * 0.1 + Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
  return P.cast<Scalar>();
}

TEST(CvEkf, JosephFormEqualsOptimalFormAndStaysSymmetricPsd) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    const Ekf3::StateMatrix P = RandomSpd(&rng);
    Ekf3 ekf;
    ekf.Set(Ekf3::StateVector::Zero(), P);
    Vector3 h(Scalar(0.3), Scalar(-0.5), Scalar(0.8));
    h.normalize();
    const Scalar R = Scalar(0.0049);
    const Scalar S = ekf.InnovationVariance(h, R);
    ekf.FuseScalar(h, Scalar(0.1), R, S);
    Eigen::Matrix<Scalar, 6, 1> H = Eigen::Matrix<Scalar, 6, 1>::Zero();
    H.head<3>() = h;
    const Eigen::Matrix<Scalar, 6, 1> b = P * H;
    const Ekf3::StateMatrix expected = P - b * b.transpose() / S;
    EXPECT_LT((ekf.P() - expected).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_EQ(ekf.P(), ekf.P().transpose());
    Eigen::SelfAdjointEigenSolver<Ekf3::StateMatrix> es(ekf.P());
    EXPECT_GT(es.eigenvalues().minCoeff(), 0);
    EXPECT_NEAR((ekf.x() - b * (Scalar(0.1) / S)).norm(), 0, 1e-6);
  }
}

TEST(CvEkf, BlockPredictEqualsDenseFPFtPlusQ) {
  std::mt19937 rng(5);
  const Ekf3::StateMatrix P = RandomSpd(&rng);
  Ekf3::StateVector x;
  x << 1, 2, 3, Scalar(0.4), Scalar(-0.5), Scalar(0.6);
  for (const AxisTransition& t : {ConstantVelocityTransition(Scalar(0.13), Scalar(1.5)),
                                  DecayingVelocityTransition(Scalar(0.7), Scalar(1.5), Scalar(2))}) {
    Ekf3 ekf;
    ekf.Set(x, P);
    ekf.Predict(t);
    Ekf3::StateMatrix F = Ekf3::StateMatrix::Identity();
    F.topRightCorner<3, 3>() = Matrix3::Identity() * t.f_pv;
    F.bottomRightCorner<3, 3>() = Matrix3::Identity() * t.f_vv;
    Ekf3::StateMatrix Q = Ekf3::StateMatrix::Zero();
    Q.topLeftCorner<3, 3>() = Matrix3::Identity() * t.q_pp;
    Q.topRightCorner<3, 3>() = Matrix3::Identity() * t.q_pv;
    Q.bottomLeftCorner<3, 3>() = Matrix3::Identity() * t.q_pv;
    Q.bottomRightCorner<3, 3>() = Matrix3::Identity() * t.q_vv;
    EXPECT_LT((ekf.P() - (F * P * F.transpose() + Q)).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_LT((ekf.x() - F * x).cwiseAbs().maxCoeff(), 1e-6);
  }
}

// An exact discretisation composes: two steps of dt equal one step of 2 dt.
TEST(CvEkf, DiscretisationComposes) {
  for (int decaying = 0; decaying < 2; ++decaying) {
    auto step = [&](Scalar dt) {
      return decaying ? DecayingVelocityTransition(dt, Scalar(1.5), Scalar(2))
                      : ConstantVelocityTransition(dt, Scalar(1.5));
    };
    Ekf2 a, b;
    Ekf2::StateMatrix P = Ekf2::StateMatrix::Identity() * Scalar(0.01);
    a.Set(Ekf2::StateVector(1, 2, Scalar(0.5), Scalar(-0.2)), P);
    b = a;
    a.Predict(step(Scalar(0.4)));
    a.Predict(step(Scalar(0.4)));
    b.Predict(step(Scalar(0.8)));
    EXPECT_LT((a.P() - b.P()).cwiseAbs().maxCoeff(), 1e-5) << decaying;
    EXPECT_LT((a.x() - b.x()).cwiseAbs().maxCoeff(), 1e-6) << decaying;
  }
}

}  // namespace
}  // namespace uwb
