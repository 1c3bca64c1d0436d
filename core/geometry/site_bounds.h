// SiteBounds: where a tag can be. A floor polygon (site frame, metres; at most kMaxBoundsVertices
// vertices, either winding, not self-intersecting) and an optional height range.
//
// Used by the trackers and the acquisition to reject fixes outside the site (which also resolves the
// two-anchor mirror ambiguity: the mirror of a fix across the anchors' line usually lies outside the
// room), by the gateway (stored with the site in SQLite, carried in ConfigPush) and by the tools.
// An empty polygon (vertex_count == 0) means "no floor bounds"; has_height false means "no height
// bounds"; a default SiteBounds contains everything.
// Plain value, fixed size, no heap; pure functions; thread-safe.
#pragma once

#include <array>
#include <cstddef>

#include "core/common/scalar.h"
#include "core/common/status.h"

namespace uwb {

inline constexpr size_t kMaxBoundsVertices = 16;

struct SiteBounds {
  std::array<Vector2, kMaxBoundsVertices> vertices{};  // floor polygon, metres, site frame
  size_t vertex_count = 0;                              // 0 = no floor bounds, else 3..16
  bool has_height = false;
  Scalar z_min_m = 0;  // height range, metres, when has_height
  Scalar z_max_m = 0;

  // An axis-aligned floor box [x0, x1] x [y0, y1] (no height range).
  static SiteBounds Box(Scalar x0, Scalar y0, Scalar x1, Scalar y1);

  bool has_floor() const { return vertex_count >= 3; }
  bool empty() const { return !has_floor() && !has_height; }

  // kInvalidArgument naming the problem: vertex_count 1, 2 or > kMaxBoundsVertices, a non-finite
  // coordinate, a polygon with (almost) zero area or with crossing edges, z_min_m > z_max_m.
  Status Validate() const;

  // True when `p` lies inside the polygon (or within `margin_m` of it) and, with a height range,
  // z in [z_min_m - margin_m, z_max_m + margin_m]. A SiteBounds that fails Validate() contains
  // everything (it must not block positioning).
  bool Contains(const Vector3& p, Scalar margin_m = 0) const;
  // The floor part only (x, y).
  bool ContainsFloor(const Vector2& p, Scalar margin_m = 0) const;
  // Distance (metres) from `p` to the floor polygon: 0 inside, else to the nearest edge.
  // 0 when there is no floor polygon.
  Scalar FloorDistance(const Vector2& p) const;
  // The point of the floor polygon (inside or on an edge) nearest to `p`: `p` itself when inside or
  // when there is no floor polygon.
  Vector2 ClosestFloorPoint(const Vector2& p) const;
};

}  // namespace uwb
