#include "core/estimation/floor_prior.h"

#include <algorithm>
#include <cmath>

namespace uwb {
namespace {

constexpr Scalar kInvSqrt2 = Scalar(0.70710678);
constexpr Scalar kInvSqrt2Pi = Scalar(0.39894228);

Scalar Pdf(Scalar z) { return kInvSqrt2Pi * std::exp(-z * z / 2); }

Scalar Cross(const Vector2& a, const Vector2& b) { return a.x() * b.y() - a.y() * b.x(); }

}  // namespace

TruncatedMoments TruncateNormal(Scalar lo, Scalar hi, Scalar sigma) {
  const Scalar a = lo / sigma, b = hi / sigma;
  // Mass of the standard normal in [a, b], from the tail nearer 0 (erfc keeps precision there).
  Scalar z;
  if (a >= 0) {
    z = (std::erfc(a * kInvSqrt2) - std::erfc(b * kInvSqrt2)) / 2;
  } else if (b <= 0) {
    z = (std::erfc(-b * kInvSqrt2) - std::erfc(-a * kInvSqrt2)) / 2;
  } else {
    z = 1 - (std::erfc(-a * kInvSqrt2) + std::erfc(b * kInvSqrt2)) / 2;
  }
  TruncatedMoments m;
  if (!(z > Scalar(1e-6))) {
    if (hi - lo < sigma) {
      m.mean = (lo + hi) / 2;
      m.variance = (hi - lo) * (hi - lo) / 12;
    } else {
      m.mean = std::abs(lo) < std::abs(hi) ? lo : hi;
      m.variance = 0;
    }
    return m;
  }
  const Scalar pa = Pdf(a), pb = Pdf(b);
  const Scalar shift = (pa - pb) / z;
  // a * pdf(a) is 0 at a = -inf; guard the products against inf * 0.
  const Scalar ta = std::isfinite(a) ? a * pa : Scalar(0), tb = std::isfinite(b) ? b * pb : Scalar(0);
  Scalar v = 1 + (ta - tb) / z - shift * shift;
  v = v < 0 ? Scalar(0) : (v > 1 ? Scalar(1) : v);
  m.mean = sigma * shift;
  m.variance = sigma * sigma * v;
  return m;
}

bool FloorChord(const SiteBounds& bounds, const Vector2& p, const Vector2& u, Scalar* lo, Scalar* hi) {
  if (!bounds.has_floor()) return false;
  Scalar s[kMaxBoundsVertices];
  size_t n = 0;
  for (size_t i = 0; i < bounds.vertex_count; ++i) {
    const Vector2& v0 = bounds.vertices[i];
    const Vector2& v1 = bounds.vertices[(i + 1) % bounds.vertex_count];
    const Vector2 e = v1 - v0;
    const Scalar den = Cross(u, e);
    if (std::abs(den) < Scalar(1e-9)) continue;  // parallel edge: its end points are on the others
    const Vector2 w = v0 - p;
    const Scalar t = Cross(w, u) / den;  // along the edge
    if (t < 0 || t >= 1) continue;       // half-open: a shared vertex counts once
    s[n++] = Cross(w, e) / den;          // along the line
  }
  std::sort(s, s + n);
  bool found = false;
  Scalar best = 0;
  for (size_t k = 0; k + 1 < n; ++k) {
    if (!(s[k + 1] > s[k])) continue;
    const Scalar mid = (s[k] + s[k + 1]) / 2;
    if (!bounds.ContainsFloor(p + mid * u)) continue;
    const Scalar d = s[k] > 0 ? s[k] : (s[k + 1] < 0 ? -s[k + 1] : Scalar(0));
    if (!found || d < best) {
      found = true;
      best = d;
      *lo = s[k];
      *hi = s[k + 1];
    }
  }
  return found;
}

}  // namespace uwb
