#include "core/geometry/site_bounds.h"

#include <cmath>

namespace uwb {
namespace {

Scalar Cross(const Vector2& a, const Vector2& b) { return a.x() * b.y() - a.y() * b.x(); }

Scalar SegmentDistance(const Vector2& p, const Vector2& a, const Vector2& b) {
  const Vector2 ab = b - a;
  const Scalar len2 = ab.squaredNorm();
  Scalar t = len2 > 0 ? (p - a).dot(ab) / len2 : Scalar(0);
  t = t < 0 ? Scalar(0) : (t > 1 ? Scalar(1) : t);
  return (a + t * ab - p).norm();
}

// Proper crossing of segments ab and cd (shared end points of neighbouring edges do not count).
bool SegmentsCross(const Vector2& a, const Vector2& b, const Vector2& c, const Vector2& d) {
  const Scalar d1 = Cross(b - a, c - a);
  const Scalar d2 = Cross(b - a, d - a);
  const Scalar d3 = Cross(d - c, a - c);
  const Scalar d4 = Cross(d - c, b - c);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}

bool InsidePolygon(const SiteBounds& b, const Vector2& p) {
  bool inside = false;
  for (size_t i = 0, j = b.vertex_count - 1; i < b.vertex_count; j = i++) {
    const Vector2& vi = b.vertices[i];
    const Vector2& vj = b.vertices[j];
    if ((vi.y() > p.y()) != (vj.y() > p.y()) &&
        p.x() < (vj.x() - vi.x()) * (p.y() - vi.y()) / (vj.y() - vi.y()) + vi.x()) {
      inside = !inside;
    }
  }
  return inside;
}

}  // namespace

SiteBounds SiteBounds::Box(Scalar x0, Scalar y0, Scalar x1, Scalar y1) {
  SiteBounds b;
  b.vertices[0] = Vector2(x0, y0);
  b.vertices[1] = Vector2(x1, y0);
  b.vertices[2] = Vector2(x1, y1);
  b.vertices[3] = Vector2(x0, y1);
  b.vertex_count = 4;
  return b;
}

Status SiteBounds::Validate() const {
  if (vertex_count > kMaxBoundsVertices) {
    return Status(StatusCode::kInvalidArgument, "bounds: more than 16 floor polygon vertices");
  }
  if (vertex_count == 1 || vertex_count == 2) {
    return Status(StatusCode::kInvalidArgument, "bounds: a floor polygon needs at least 3 vertices");
  }
  for (size_t i = 0; i < vertex_count; ++i) {
    if (!vertices[i].allFinite()) {
      return Status(StatusCode::kInvalidArgument, "bounds: non-finite floor polygon vertex");
    }
  }
  if (has_floor()) {
    Scalar area2 = 0;
    Scalar extent = 0;
    for (size_t i = 0, j = vertex_count - 1; i < vertex_count; j = i++) {
      area2 += Cross(vertices[j], vertices[i]);
      extent = std::fmax(extent, (vertices[i] - vertices[0]).norm());
    }
    if (!(std::abs(area2) > Scalar(1e-3) * extent * extent) || !(extent > Scalar(0.01))) {
      return Status(StatusCode::kInvalidArgument, "bounds: the floor polygon has (almost) no area");
    }
    for (size_t i = 0; i < vertex_count; ++i) {
      const size_t in = (i + 1) % vertex_count;
      for (size_t k = i + 1; k < vertex_count; ++k) {
        const size_t kn = (k + 1) % vertex_count;
        if (k == in || kn == i) continue;  // neighbouring edges
        if (SegmentsCross(vertices[i], vertices[in], vertices[k], vertices[kn])) {
          return Status(StatusCode::kInvalidArgument, "bounds: floor polygon edges cross each other");
        }
      }
    }
  }
  if (has_height && (!std::isfinite(z_min_m) || !std::isfinite(z_max_m) || z_min_m > z_max_m)) {
    return Status(StatusCode::kInvalidArgument, "bounds: height range needs finite z_min_m <= z_max_m");
  }
  return Status::Ok();
}

Scalar SiteBounds::FloorDistance(const Vector2& p) const {
  if (!has_floor() || vertex_count > kMaxBoundsVertices) return 0;
  if (InsidePolygon(*this, p)) return 0;
  Scalar best = Scalar(1e30);
  for (size_t i = 0, j = vertex_count - 1; i < vertex_count; j = i++) {
    best = std::fmin(best, SegmentDistance(p, vertices[j], vertices[i]));
  }
  return best;
}

Vector2 SiteBounds::ClosestFloorPoint(const Vector2& p) const {
  if (!has_floor() || vertex_count > kMaxBoundsVertices || InsidePolygon(*this, p)) return p;
  Scalar best = Scalar(1e30);
  Vector2 out = p;
  for (size_t i = 0, j = vertex_count - 1; i < vertex_count; j = i++) {
    const Vector2 ab = vertices[i] - vertices[j];
    const Scalar len2 = ab.squaredNorm();
    Scalar t = len2 > 0 ? (p - vertices[j]).dot(ab) / len2 : Scalar(0);
    t = t < 0 ? Scalar(0) : (t > 1 ? Scalar(1) : t);
    const Vector2 q = vertices[j] + t * ab;
    const Scalar d = (q - p).norm();
    if (d < best) {
      best = d;
      out = q;
    }
  }
  return out;
}

bool SiteBounds::ContainsFloor(const Vector2& p, Scalar margin_m) const {
  if (!has_floor() || vertex_count > kMaxBoundsVertices) return true;
  if (!p.allFinite()) return false;
  return FloorDistance(p) <= margin_m;
}

bool SiteBounds::Contains(const Vector3& p, Scalar margin_m) const {
  if (!Validate().ok()) return true;
  if (!ContainsFloor(p.head<2>(), margin_m)) return false;
  if (has_height && !(p.z() >= z_min_m - margin_m && p.z() <= z_max_m + margin_m)) return false;
  return true;
}

}  // namespace uwb
