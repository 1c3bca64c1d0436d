// TrackFilter<D>: the one filter the TagTracker runs, for D = 3 (x y z) or D = 2 (x y, the tag at a
// known height). It wraps CvEkf<D> with what the tracker needs in site coordinates: range terms to
// an anchor, the robust scalar update, the motion models of each tracker state, damping of the
// velocity along directions no anchor observes, position diffusion, and the site-bounds constraint.
//
// Frame: site frame, metres, z up; in 2-D the z of every site position is `height_m()`.
// No heap (fixed-size Eigen), header-only; not thread-safe.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "core/common/scalar.h"
#include "core/estimation/cv_ekf.h"
#include "core/estimation/floor_prior.h"
#include "core/estimation/motion_model.h"
#include "core/estimation/range_model.h"
#include "core/geometry/site_bounds.h"

namespace uwb {

template <int D>
class TrackFilter {
 public:
  static_assert(D == 2 || D == 3, "TrackFilter is 2-D or 3-D");
  using Ekf = CvEkf<D>;
  using Vec = typename Ekf::AxisVector;
  using Mat = typename Ekf::AxisMatrix;

  struct RangeTerms {
    Scalar predicted_m = 0;
    Vec gradient = Vec::Zero();     // d range / d position (D axes); zero when !jacobian_valid
    bool jacobian_valid = false;
    Scalar predicted_variance_m2 = 0;  // variance of the predicted range (H P H^T, or trace bound)
  };

  // `position` in the site frame; in 2-D its z becomes the fixed height.
  void Initialise(const Vector3& position, const Matrix3& position_covariance, Scalar velocity_variance) {
    ekf_.Initialise(position.template head<D>(), Vec::Zero(), position_covariance.template topLeftCorner<D, D>(),
                    velocity_variance);
    if (D == 2) height_m_ = position.z();
  }
  void set_height_m(Scalar z) { height_m_ = z; }
  Scalar height_m() const { return height_m_; }

  Vector3 SitePosition() const { return ToSite(ekf_.position(), height_m_); }
  Vector3 SiteVelocity() const { return ToSite(ekf_.velocity(), Scalar(0)); }
  Matrix3 SitePositionCovariance() const {
    Matrix3 c = Matrix3::Zero();
    c.template topLeftCorner<D, D>() = ekf_.position_covariance();
    return c;
  }
  Scalar PositionSigma() const { return std::sqrt(ekf_.position_variance_trace()); }
  Scalar Speed() const { return ekf_.velocity().norm(); }
  bool IsFinite() const { return ekf_.IsFinite(); }

  RangeTerms Range(const Vector3& anchor) const {
    const RangePrediction pred = PredictRange(SitePosition(), anchor);
    RangeTerms t;
    t.predicted_m = pred.range_m;
    t.jacobian_valid = pred.jacobian_valid;
    if (pred.jacobian_valid) {
      t.gradient = pred.gradient.template head<D>();
      t.predicted_variance_m2 = ekf_.InnovationVariance(t.gradient, 0);
    } else {
      // |p - a| is 1-Lipschitz in p: var(predicted range) <= trace(P_pos).
      t.predicted_variance_m2 = ekf_.position_variance_trace();
    }
    return t;
  }

  // Scalar update. REQUIRES: t.jacobian_valid, innovation_variance == t.predicted_variance_m2 + r_var.
  // `observed` (optional): the update moves the state only within these directions
  // (ObservedProjector), so an under-determined track does not slide along its constraint.
  void Fuse(const RangeTerms& t, Scalar innovation, Scalar r_var, Scalar innovation_variance,
            const Mat* observed = nullptr) {
    ekf_.FuseScalar(t.gradient, innovation, r_var, innovation_variance, true, observed);
  }

  // Motion models. Each predicts by dt_s >= 0.
  void PredictConstantVelocity(Scalar dt_s, Scalar accel_noise) {
    if (dt_s > 0) ekf_.Predict(ConstantVelocityTransition(dt_s, accel_noise));
  }
  void PredictDecaying(Scalar dt_s, Scalar accel_noise, Scalar tau_s) {
    if (dt_s > 0) ekf_.Predict(DecayingVelocityTransition(dt_s, accel_noise, tau_s));
  }

  // Projector onto the span of `gradients` (unit range gradients of the heard anchors): the
  // directions they observe. Directions with less than 5 % of the strongest eigenvalue of
  // sum(g g^T) count as unobserved.
  static Mat ObservedProjector(const Vec* gradients, int count) {
    Mat gram = Mat::Zero();
    for (int i = 0; i < count; ++i) gram.noalias() += gradients[i] * gradients[i].transpose();
    Eigen::SelfAdjointEigenSolver<Mat> eig(gram);
    const Scalar top = eig.eigenvalues()(D - 1);
    Mat observed = Mat::Zero();
    for (int k = 0; k < D; ++k) {
      if (top > 0 && eig.eigenvalues()(k) > Scalar(0.05) * top) {
        observed.noalias() += eig.eigenvectors().col(k) * eig.eigenvectors().col(k).transpose();
      }
    }
    return observed;
  }
  // Velocity along the unobserved directions decays by `factor` (0..1): v <- A v with
  // A = O + factor (I - O), O = `observed`; the covariance follows (P <- T P T^T, T = diag(I, A)).
  void DampUnobservedVelocity(const Mat& observed, Scalar factor) {
    ApplyVelocityMap(observed + factor * (Mat::Identity() - observed));
  }
  // Along every unobserved direction u (unit, orthogonal to `observed`), the position variance is
  // raised to at least `variance`: the doubt of an under-determined track shows in its ellipse even
  // when the constraint manifold curves (the estimate moves along it and relinearisation would
  // otherwise rotate the grown variance into observed directions, where updates shrink it).
  void FloorUnobservedPositionVariance(const Mat& observed, Scalar variance) {
    Eigen::SelfAdjointEigenSolver<Mat> eig(Mat::Identity() - observed);
    typename Ekf::StateMatrix P = ekf_.P();
    bool changed = false;
    for (int k = 0; k < D; ++k) {
      if (eig.eigenvalues()(k) < Scalar(0.5)) continue;  // an observed direction
      const Vec u = eig.eigenvectors().col(k);
      const Scalar have = u.dot(P.template topLeftCorner<D, D>() * u);
      if (have < variance) {
        P.template topLeftCorner<D, D>() += (variance - have) * (u * u.transpose());
        changed = true;
      }
    }
    if (changed) ekf_.Set(ekf_.x(), P);
  }
  // v <- 0 with variance `velocity_variance` and no position-velocity correlation.
  void ZeroVelocity(Scalar velocity_variance) {
    typename Ekf::StateVector x = ekf_.x();
    typename Ekf::StateMatrix P = ekf_.P();
    x.template tail<D>().setZero();
    P.template topRightCorner<D, D>().setZero();
    P.template bottomLeftCorner<D, D>().setZero();
    P.template bottomRightCorner<D, D>() = Mat::Identity() * velocity_variance;
    ekf_.Set(x, P);
  }
  // Velocity covariance raised to at least `velocity_variance` per axis (motion starting).
  void WidenVelocity(Scalar velocity_variance) {
    typename Ekf::StateMatrix P = ekf_.P();
    for (int k = 0; k < D; ++k) {
      if (P(D + k, D + k) < velocity_variance) P(D + k, D + k) = velocity_variance;
    }
    ekf_.Set(ekf_.x(), P);
  }
  // Position covariance += variance * I (diffusion of a held position).
  void AddPositionVariance(Scalar variance) {
    typename Ekf::StateMatrix P = ekf_.P();
    P.template topLeftCorner<D, D>() += Mat::Identity() * variance;
    ekf_.Set(ekf_.x(), P);
  }
  // Moves the position (state only) back to the floor polygon when it lies more than `margin_m`
  // outside; returns whether it moved. The height range is enforced the same way in 3-D.
  bool KeepInside(const SiteBounds& bounds, Scalar margin_m) {
    if (bounds.empty() || !bounds.Validate().ok()) return false;
    typename Ekf::StateVector x = ekf_.x();
    bool moved = false;
    const Vector2 xy = x.template head<2>();
    if (bounds.has_floor() && bounds.FloorDistance(xy) > margin_m) {
      const Vector2 q = bounds.ClosestFloorPoint(xy);
      x.template head<2>() = q;
      moved = true;
    }
    if (D == 3 && bounds.has_height) {
      const Scalar lo = bounds.z_min_m - margin_m, hi = bounds.z_max_m + margin_m;
      Scalar& z = x(D == 3 ? 2 : 0);
      if (z < lo || z > hi) {
        z = z < lo ? lo : hi;
        moved = true;
      }
    }
    if (moved) ekf_.Set(x, ekf_.P());
    return moved;
  }
  // The floor polygon of `bounds` as a uniform prior on the horizontal position (floor_prior.h):
  // along each principal axis of the horizontal covariance (the wider first) the Gaussian is cut to
  // the floor's chord through the estimate; the cut's mean and variance move the whole state
  // through its covariance (as a measurement along that axis would). Meant for a reported copy of
  // the filter, not the running one: applied at every update it would count the floor again each
  // time. No-op without a floor.
  void TruncateToFloor(const SiteBounds& bounds) {
    typename Ekf::StateVector x = ekf_.x();
    typename Ekf::StateMatrix P = ekf_.P();
    TruncateStateToFloor(bounds, &x, &P);
    ekf_.Set(x, P);
  }
  // 3-D only (no-op in 2-D): state-only pull of z towards `target_z` with variance r_var.
  void PullHeight(Scalar target_z, Scalar r_var) {
    if (D != 3) return;
    Vec h = Vec::Zero();
    h(D - 1) = 1;
    const Scalar innovation = target_z - ekf_.position()(D - 1);
    const typename Ekf::StateVector b = ekf_.P().template leftCols<D>() * h;
    typename Ekf::StateVector x = ekf_.x() + b / (b(D - 1) + r_var) * innovation;
    ekf_.Set(x, ekf_.P());
  }

  const Ekf& ekf() const { return ekf_; }

 private:
  static Vector3 ToSite(const Vec& v, Scalar z) {
    Vector3 out;
    if constexpr (D == 3) {
      out = v;
    } else {
      out << v, z;
    }
    return out;
  }
  void ApplyVelocityMap(const Mat& A) {
    typename Ekf::StateVector x = ekf_.x();
    typename Ekf::StateMatrix P = ekf_.P();
    x.template tail<D>() = A * x.template tail<D>();
    const Mat pv = P.template topRightCorner<D, D>() * A.transpose();
    P.template topRightCorner<D, D>() = pv;
    P.template bottomLeftCorner<D, D>() = pv.transpose();
    P.template bottomRightCorner<D, D>() = A * P.template bottomRightCorner<D, D>() * A.transpose();
    ekf_.Set(x, P);
  }

  Ekf ekf_;
  Scalar height_m_ = 0;  // 2-D: the tag's fixed height
};

}  // namespace uwb
