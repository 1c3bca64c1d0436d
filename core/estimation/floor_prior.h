// The site's floor polygon as a prior on the tag's horizontal position: the tag is somewhere on the
// floor, with no place preferred (a uniform prior). Applied to the tracker's Gaussian estimate by
// truncation (D. Simon and T. Chia, "Kalman filtering with state equality constraints" / PDF
// truncation): along each principal axis of the horizontal covariance, the Gaussian is cut to the
// floor's chord through the estimate and replaced by the cut distribution's mean and variance.
// Where the ranges pin the position, nothing changes; along a direction they hardly observe (two
// anchors at the two ends of a corridor), the estimate moves to the middle of the floor's extent
// there and its variance becomes that of a uniform one (length^2 / 12), instead of sitting on a wall.
// Pure functions, float, no heap; thread-safe.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "core/common/scalar.h"
#include "core/geometry/site_bounds.h"

namespace uwb {

struct TruncatedMoments {
  Scalar mean = 0;      // of the cut distribution, relative to the Gaussian's mean
  Scalar variance = 0;
};

// Mean and variance of N(0, sigma^2) restricted to [lo, hi]. REQUIRES: lo < hi, sigma > 0. Where
// the cut keeps almost no mass the limits are used: the interval's uniform distribution when it is
// narrow against sigma, else its end nearer 0.
TruncatedMoments TruncateNormal(Scalar lo, Scalar hi, Scalar sigma);

// The interval [*lo, *hi] of s for which p + s u lies on the floor polygon of `bounds`: the one
// containing s = 0, or the nearest one when p is off the floor. `u` must be a unit vector. false when
// the bounds have no floor or the line misses it.
bool FloorChord(const SiteBounds& bounds, const Vector2& p, const Vector2& u, Scalar* lo, Scalar* hi);

// Applies the floor prior to a Gaussian state (mean *x, covariance *P) whose first two entries are
// the horizontal position (site frame, metres): along each principal axis of that 2 x 2 block, the
// wider first, the Gaussian is cut to the floor's chord through the mean, and the cut's mean and
// variance move the whole state through its covariance (as a measurement along that axis would).
// Meant for a reported copy of a filter's state: applied at every update it would count the floor
// again each time. No-op without a floor. Float or double states; no heap.
template <typename Vec, typename Mat>
void TruncateStateToFloor(const SiteBounds& bounds, Vec* x, Mat* P) {
  using T = typename Vec::Scalar;
  using Mat2 = Eigen::Matrix<T, 2, 2>;
  if (!bounds.has_floor()) return;
  const Eigen::SelfAdjointEigenSolver<Mat2> eig(P->template topLeftCorner<2, 2>().eval());
  for (int k = 1; k >= 0; --k) {
    const Eigen::Matrix<T, 2, 1> u = eig.eigenvectors().col(k);
    const Vec b = P->template leftCols<2>() * u;  // cov(state, u . xy)
    const T var = u.dot(b.template head<2>());
    if (!(var > T(1e-12))) continue;
    Scalar lo = 0, hi = 0;
    if (!FloorChord(bounds, x->template head<2>().template cast<Scalar>(), u.template cast<Scalar>(), &lo, &hi)) {
      continue;
    }
    const T sigma = std::sqrt(var);
    if (T(lo) < -5 * sigma && T(hi) > 5 * sigma) continue;  // the floor cuts nothing worth a change
    const TruncatedMoments m = TruncateNormal(lo, hi, static_cast<Scalar>(sigma));
    *x += b * (T(m.mean) / var);
    *P -= (b * b.transpose()) * ((1 - T(m.variance) / var) / var);
  }
}

}  // namespace uwb
