// CvEkf<kAxes>: the numeric core of the tag tracker, a constant-velocity Kalman filter over
// kAxes position axes (3: x y z; 2: x y with the height held outside the filter).
//
// State x = [p (kAxes, metres); v (kAxes, m/s)], site frame; covariance P (SI units squared).
// Predict() applies one AxisTransition (core/estimation/motion_model.h) to every axis, exploiting the
// block structure (O(n^2)). FuseScalar() is the one scalar measurement update every measurement model
// calls: H = [h^T 0] (the measurement depends on position only), Joseph-form covariance update
// P <- (I - K H) P (I - K H)^T + K R K^T computed as two rank-1 corrections, then symmetrised.
// No heap (fixed-size Eigen); header-only so it inlines into the tracker. Not thread-safe.
#pragma once

#include <Eigen/Core>

#include "core/common/scalar.h"
#include "core/estimation/motion_model.h"

namespace uwb {

template <int kAxes>
class CvEkf {
 public:
  static_assert(kAxes == 2 || kAxes == 3, "CvEkf supports 2 or 3 axes");
  static constexpr int kStates = 2 * kAxes;
  using StateVector = Eigen::Matrix<Scalar, kStates, 1>;
  using StateMatrix = Eigen::Matrix<Scalar, kStates, kStates>;
  using AxisVector = Eigen::Matrix<Scalar, kAxes, 1>;
  using AxisMatrix = Eigen::Matrix<Scalar, kAxes, kAxes>;

  // Position/velocity uncorrelated; velocity covariance velocity_variance * I.
  void Initialise(const AxisVector& position, const AxisVector& velocity,
                  const AxisMatrix& position_covariance, Scalar velocity_variance) {
    x_.template head<kAxes>() = position;
    x_.template tail<kAxes>() = velocity;
    P_.setZero();
    P_.template topLeftCorner<kAxes, kAxes>() = position_covariance;
    P_.template bottomRightCorner<kAxes, kAxes>() = AxisMatrix::Identity() * velocity_variance;
  }

  // Full state set (tests, mode conversion).
  void Set(const StateVector& x, const StateMatrix& P) {
    x_ = x;
    P_ = P;
  }

  void Predict(const AxisTransition& t) {
    x_.template head<kAxes>() += t.f_pv * x_.template tail<kAxes>();
    x_.template tail<kAxes>() *= t.f_vv;
    const AxisMatrix A = P_.template topLeftCorner<kAxes, kAxes>();
    const AxisMatrix B = P_.template topRightCorner<kAxes, kAxes>();
    const AxisMatrix C = P_.template bottomRightCorner<kAxes, kAxes>();
    const AxisMatrix I = AxisMatrix::Identity();
    const AxisMatrix B_new = t.f_vv * (B + t.f_pv * C) + t.q_pv * I;
    P_.template topLeftCorner<kAxes, kAxes>() =
        A + t.f_pv * (B + B.transpose()) + (t.f_pv * t.f_pv) * C + t.q_pp * I;
    P_.template topRightCorner<kAxes, kAxes>() = B_new;
    P_.template bottomLeftCorner<kAxes, kAxes>() = B_new.transpose();
    P_.template bottomRightCorner<kAxes, kAxes>() = (t.f_vv * t.f_vv) * C + t.q_vv * I;
  }

  // H P H^T + R for H = [h^T 0], measurement variance r_var.
  Scalar InnovationVariance(const AxisVector& h, Scalar r_var) const {
    return h.dot(P_.template topLeftCorner<kAxes, kAxes>() * h) + r_var;
  }

  // Joseph-form scalar update. REQUIRES: innovation_variance == InnovationVariance(h, r_var) > 0.
  // With update_covariance false only the state moves. With `gain_projector` (a projector on the
  // axes) the gain of the position and of the velocity is projected by it: the update then moves
  // nothing along the directions it removes (used when the geometry cannot observe them); the
  // Joseph form keeps the covariance right for that sub-optimal gain.
  void FuseScalar(const AxisVector& h, Scalar innovation, Scalar r_var, Scalar innovation_variance,
                  bool update_covariance = true, const AxisMatrix* gain_projector = nullptr) {
    const StateVector b = P_.template leftCols<kAxes>() * h;  // P H^T
    StateVector K = b / innovation_variance;
    if (gain_projector != nullptr) {
      K.template head<kAxes>() = *gain_projector * K.template head<kAxes>();
      K.template tail<kAxes>() = *gain_projector * K.template tail<kAxes>();
    }
    x_ += K * innovation;
    if (!update_covariance) return;
    // (I - K H) P = P - K (H P) = P - K b^T  (P symmetric; any gain K)
    StateMatrix M = P_;
    M.noalias() -= K * b.transpose();
    // ((I - K H) P) (I - K H)^T = M - (M H^T) K^T
    const StateVector c = M.template leftCols<kAxes>() * h;
    M.noalias() -= c * K.transpose();
    M.noalias() += (r_var * K) * K.transpose();
    P_ = Scalar(0.5) * (M + M.transpose());
  }

  // A NaN/Inf anywhere in P reaches its diagonal within one predict/update; checking it is cheaper.
  bool IsFinite() const { return x_.allFinite() && P_.diagonal().allFinite(); }

  AxisVector position() const { return x_.template head<kAxes>(); }
  AxisVector velocity() const { return x_.template tail<kAxes>(); }
  AxisMatrix position_covariance() const { return P_.template topLeftCorner<kAxes, kAxes>(); }
  Scalar position_variance_trace() const { return P_.template topLeftCorner<kAxes, kAxes>().trace(); }
  const StateVector& x() const { return x_; }
  const StateMatrix& P() const { return P_; }

 private:
  StateVector x_ = StateVector::Zero();
  StateMatrix P_ = StateMatrix::Identity();
};

}  // namespace uwb
