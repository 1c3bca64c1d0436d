// AcquireInBounds: an initial fix that respects the site bounds.
//
// First Acquire() (multilateration, acquisition.h); its fix is refused (kOutOfRange) when it lies
// more than bounds_margin_m outside `bounds`. In 2-D (FilterMode::kFixedHeight) with a floor polygon
// and exactly two anchors heard within init_window_s, the two range circles (horizontal radii
// sqrt(r^2 - dz^2)) meet in two points mirrored across the line through the anchors; the fix is the
// one inside the bounds when the other lies outside (kAcquiredByBounds), or their midpoint when the
// two are too close to tell apart (the covariance then spans both). Circles that miss each other by
// less than 3 combined sigmas count as touching. Both inside, or both outside: kDegenerate /
// kOutOfRange. The covariance of a two-anchor fix is J^-1 diag(sigma^2) J^-T of the two range
// gradients. Pure; no heap; thread-safe.
#pragma once

#include <cstdint>

#include "core/common/status.h"
#include "core/estimation/acquisition.h"
#include "core/estimation/anchor_table.h"
#include "core/estimation/filter_settings.h"
#include "core/geometry/site_bounds.h"

namespace uwb {

struct BoundedAcquisition {
  Acquisition acquisition;
  bool by_bounds = false;  // the two-anchor fix whose mirror the bounds excluded
};

Result<BoundedAcquisition> AcquireInBounds(const AcquisitionBuffer& buffer, const AnchorTable& anchors, int64_t t_ns,
                                           const FilterSettings& settings, const SiteBounds& bounds);

}  // namespace uwb
