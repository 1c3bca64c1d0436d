// Anchor layout analysis shared by multilateration and DOP: the normalising frame and the
// degenerate-geometry checks (too few, coincident, collinear, coplanar).
//
// Frame: site frame, metres. No heap; `anchors` is a caller-owned array read during the call only.
// Thread-safe.
#pragma once

#include <cstddef>

#include "core/common/scalar.h"
#include "core/common/status.h"

namespace uwb {

// Normalised coordinates: q = (p - centroid) / scale.
struct AnchorFrame {
  Vector3 centroid = Vector3::Zero();  // mean anchor position, metres
  Scalar scale = 1;                    // RMS anchor distance from the centroid, metres (> 0)
  // Unit normal of the anchors' best-fit plane through the centroid (smallest principal axis).
  Vector3 plane_normal = Vector3::UnitZ();
  // RMS spread along the 2nd and 3rd principal axes over that along the 1st (3D), or the 2nd
  // horizontal axis over the 1st (fixed height: xy only; third_axis_ratio is then 0).
  Scalar second_axis_ratio = 0;
  Scalar third_axis_ratio = 0;
  // 3D with allow_coplanar: the anchors lie (nearly) in one plane (third_axis_ratio below the
  // threshold). z then has a mirror ambiguity across that plane that only outside knowledge (a
  // height range) resolves.
  bool coplanar = false;
};

// kInvalidArgument: null array or a non-finite anchor. kDegenerate: fewer than 4 anchors (3D) or
// 3 (fixed height), anchors coincident, collinear (in xy when fixed height), or coplanar (3D);
// a spread ratio below `min_spread_ratio` counts as zero. With `allow_coplanar`, coplanar anchors in
// 3D are no error: the frame comes back with `coplanar` set (collinear ones still fail).
Result<AnchorFrame> AnalyzeAnchorGeometry(const Vector3* anchors, size_t count, bool fixed_height_mode,
                                          Scalar min_spread_ratio, bool allow_coplanar = false);

}  // namespace uwb
