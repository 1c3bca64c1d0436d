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

}  // namespace uwb
