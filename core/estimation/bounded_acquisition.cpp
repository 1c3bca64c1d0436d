#include "core/estimation/bounded_acquisition.h"

#include <cmath>

#include <Eigen/LU>

namespace uwb {
namespace {

struct Heard {
  uint16_t index[2] = {0, 0};
  int64_t t_ns[2] = {0, 0};
  int count = 0;  // anchors in the window (only the first two are kept)
};

Heard HeardInWindow(const AcquisitionBuffer& buffer, const AnchorTable& anchors, int64_t t_ns,
                    const FilterSettings& settings) {
  const int64_t window_ns = static_cast<int64_t>(static_cast<double>(settings.init_window_s) * 1e9);
  Heard h;
  for (uint16_t i = 0; i < anchors.size(); ++i) {
    const AcquisitionBuffer::Entry& e = buffer.at(i);
    if (!e.valid || e.t_ns > t_ns || t_ns - e.t_ns > window_ns) continue;
    if (h.count < 2) {
      h.index[h.count] = i;
      h.t_ns[h.count] = e.t_ns;
    }
    ++h.count;
  }
  return h;
}

Result<BoundedAcquisition> TwoAnchorFix(const AcquisitionBuffer& buffer, const AnchorTable& anchors,
                                        const Heard& heard, const FilterSettings& settings,
                                        const SiteBounds& bounds) {
  const Scalar z = settings.fixed_height_m;
  const AcquisitionBuffer::Entry& e1 = buffer.at(heard.index[0]);
  const AcquisitionBuffer::Entry& e2 = buffer.at(heard.index[1]);
  const Vector3& a1 = anchors.at(heard.index[0]).position;
  const Vector3& a2 = anchors.at(heard.index[1]).position;
  const Vector2 c1 = a1.head<2>(), c2 = a2.head<2>();
  const Scalar dz1 = a1.z() - z, dz2 = a2.z() - z;
  const Scalar rho1 = std::sqrt(std::fmax(Scalar(0), e1.range_m * e1.range_m - dz1 * dz1));
  const Scalar rho2 = std::sqrt(std::fmax(Scalar(0), e2.range_m * e2.range_m - dz2 * dz2));
  const Scalar d = (c2 - c1).norm();
  if (!(d > Scalar(0.05))) return Status(StatusCode::kDegenerate, "two anchors at the same place");
  const Vector2 u = (c2 - c1) / d;
  const Vector2 perp(-u.y(), u.x());
  const Scalar a = (rho1 * rho1 - rho2 * rho2 + d * d) / (2 * d);
  Scalar h2 = rho1 * rho1 - a * a;
  const Scalar sigma = std::sqrt(e1.sigma_m * e1.sigma_m + e2.sigma_m * e2.sigma_m);
  if (h2 < 0) {
    const Scalar gap = std::fmin(std::abs(rho1 + rho2 - d), std::abs(d - std::abs(rho1 - rho2)));
    if (!(gap <= 3 * sigma)) return Status(StatusCode::kOutOfRange, "two-anchor ranges do not intersect");
    h2 = 0;
  }
  const Scalar h = std::sqrt(h2);
  const Vector2 base = c1 + a * u;
  const Vector2 p_plus = base + h * perp, p_minus = base - h * perp;
  const Scalar margin = settings.bounds_margin_m;
  const bool in_plus = bounds.FloorDistance(p_plus) <= margin;
  const bool in_minus = bounds.FloorDistance(p_minus) <= margin;
  Vector2 fix;
  Scalar spread_var = 0;  // extra variance along perp when the two solutions merge
  if (h < 2 * sigma) {
    if (!in_plus && !in_minus) return Status(StatusCode::kOutOfRange, "two-anchor fix outside the site bounds");
    fix = base;
    spread_var = h * h + sigma * sigma;
  } else if (in_plus != in_minus) {
    fix = in_plus ? p_plus : p_minus;
  } else if (in_plus) {
    return Status(StatusCode::kDegenerate, "two-anchor fix ambiguous: both solutions inside the site bounds");
  } else {
    return Status(StatusCode::kOutOfRange, "two-anchor fix outside the site bounds");
  }
  const Vector3 p(fix.x(), fix.y(), z);
  Matrix2 J;
  J.row(0) = ((p - a1) / std::fmax((p - a1).norm(), Scalar(1e-3))).head<2>().transpose();
  J.row(1) = ((p - a2) / std::fmax((p - a2).norm(), Scalar(1e-3))).head<2>().transpose();
  const Scalar det = J.determinant();
  Matrix2 cov;
  if (std::abs(det) > Scalar(0.05)) {
    const Matrix2 Ji = J.inverse();
    Matrix2 R = Matrix2::Zero();
    R(0, 0) = e1.sigma_m * e1.sigma_m;
    R(1, 1) = e2.sigma_m * e2.sigma_m;
    cov = Ji * R * Ji.transpose();
  } else {
    // Tag near the anchors' line: along-line well known, across-line only as well as h allows.
    cov = u * u.transpose() * (sigma * sigma) + perp * perp.transpose() * (sigma * sigma + h * sigma);
  }
  cov += perp * perp.transpose() * spread_var;
  BoundedAcquisition out;
  out.by_bounds = spread_var == 0;
  out.acquisition.solution.position = p;
  out.acquisition.solution.covariance.setZero();
  out.acquisition.solution.covariance.topLeftCorner<2, 2>() = cov;
  out.acquisition.solution.rms_residual_m = 0;
  out.acquisition.anchors_used = 2;
  const int64_t span = heard.t_ns[0] > heard.t_ns[1] ? heard.t_ns[0] - heard.t_ns[1] : heard.t_ns[1] - heard.t_ns[0];
  out.acquisition.time_span_s = static_cast<Scalar>(static_cast<double>(span) * 1e-9);
  return out;
}

}  // namespace

Result<BoundedAcquisition> AcquireInBounds(const AcquisitionBuffer& buffer, const AnchorTable& anchors, int64_t t_ns,
                                           const FilterSettings& settings, const SiteBounds& bounds) {
  const Result<Acquisition> acq = Acquire(buffer, anchors, t_ns, settings, &bounds);
  if (acq.ok()) {
    if (!bounds.Contains(acq->solution.position, settings.bounds_margin_m)) {
      return Status(StatusCode::kOutOfRange, "fix outside the site bounds");
    }
    BoundedAcquisition out;
    out.acquisition = acq.value();
    return out;
  }
  if (settings.mode != FilterMode::kFixedHeight || !bounds.has_floor() || !bounds.Validate().ok()) {
    return acq.status();
  }
  const Heard heard = HeardInWindow(buffer, anchors, t_ns, settings);
  if (heard.count != 2) return acq.status();
  return TwoAnchorFix(buffer, anchors, heard, settings, bounds);
}

}  // namespace uwb
