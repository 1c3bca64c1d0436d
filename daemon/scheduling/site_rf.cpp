#include "daemon/scheduling/site_rf.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace uwb {
namespace {

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Parameters (t along p->q, u along a->b) of the 2-D intersection of two segments; false when they
// do not intersect (parallel segments never count: a link grazing along a wall is not blocked).
bool SegmentIntersection(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b, double* t_out) {
  const Eigen::Vector2d r = q - p, s = b - a;
  const double den = Cross(r, s);
  if (std::abs(den) < 1e-12) return false;
  const double t = Cross(a - p, s) / den;
  const double u = Cross(a - p, r) / den;
  if (t < 0 || t > 1 || u < 0 || u > 1) return false;
  *t_out = t;
  return true;
}

bool InsidePolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

bool Finite(const Eigen::Vector2d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

}  // namespace

bool CrossesWall(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const RfWall& w) {
  double t = 0;
  if (!SegmentIntersection(p.head<2>(), q.head<2>(), w.a, w.b, &t)) return false;
  const double z = p.z() + t * (q.z() - p.z());
  return z >= 0 && z <= w.height_m;
}

bool CrossesObstacle(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const RfObstacle& o) {
  if (o.footprint.size() < 3) return false;
  // Clip the segment to the slab z in [z_min, z_max].
  double t0 = 0, t1 = 1;
  const double dz = q.z() - p.z();
  if (std::abs(dz) < 1e-12) {
    if (p.z() < o.z_min_m || p.z() > o.z_max_m) return false;
  } else {
    double ta = (o.z_min_m - p.z()) / dz, tb = (o.z_max_m - p.z()) / dz;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  const Eigen::Vector2d a = (p + t0 * (q - p)).head<2>();
  const Eigen::Vector2d b = (p + t1 * (q - p)).head<2>();
  if (InsidePolygon(o.footprint, a) || InsidePolygon(o.footprint, b)) return true;
  for (size_t i = 0, j = o.footprint.size() - 1; i < o.footprint.size(); j = i++) {
    double t = 0;
    if (SegmentIntersection(a, b, o.footprint[j], o.footprint[i], &t)) return true;
  }
  return false;
}

SiteRf::SiteRf(RfModel model, std::vector<RfWall> walls, std::vector<RfObstacle> obstacles)
    : model_(model), walls_(std::move(walls)), obstacles_(std::move(obstacles)) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  for (const RfObstacle& o : obstacles_) {
    std::array<double, 6> b = {inf, inf, -inf, -inf, o.z_min_m, o.z_max_m};
    for (const auto& v : o.footprint) {
      b[0] = std::min(b[0], v.x()), b[1] = std::min(b[1], v.y());
      b[2] = std::max(b[2], v.x()), b[3] = std::max(b[3], v.y());
    }
    boxes_.push_back(b);
  }
}

bool SiteRf::MayCross(size_t i, const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  const std::array<double, 6>& b = boxes_[i];
  return std::max(p.x(), q.x()) >= b[0] && std::min(p.x(), q.x()) <= b[2] && std::max(p.y(), q.y()) >= b[1] &&
         std::min(p.y(), q.y()) <= b[3] && std::max(p.z(), q.z()) >= b[4] && std::min(p.z(), q.z()) <= b[5];
}

Status SiteRf::Validate() const {
  const RfModel& m = model_;
  for (double v : {m.tx_power_dbm, m.path_loss_1m_db, m.path_loss_exponent, m.sensitivity_dbm,
                   m.interference_floor_dbm, m.capture_margin_db, m.planning_margin_db})
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "rf model: a value is not finite");
  if (m.path_loss_exponent <= 0)
    return Status(StatusCode::kInvalidArgument, "rf model: path_loss_exponent must be > 0");
  for (size_t i = 0; i < walls_.size(); ++i) {
    const RfWall& w = walls_[i];
    const std::string at = "walls[" + std::to_string(i) + "]: ";
    if (!Finite(w.a) || !Finite(w.b) || !std::isfinite(w.height_m) || !std::isfinite(w.attenuation_db))
      return Status(StatusCode::kInvalidArgument, at + "a value is not finite");
    if ((w.b - w.a).norm() < 1e-3) return Status(StatusCode::kInvalidArgument, at + "zero length");
    if (w.height_m <= 0) return Status(StatusCode::kInvalidArgument, at + "height_m must be > 0");
    if (w.attenuation_db < 0) return Status(StatusCode::kInvalidArgument, at + "attenuation_db must be >= 0");
  }
  for (size_t i = 0; i < obstacles_.size(); ++i) {
    const RfObstacle& o = obstacles_[i];
    const std::string at = "obstacles[" + std::to_string(i) + "]: ";
    if (o.footprint.size() < 3 || o.footprint.size() > 16)
      return Status(StatusCode::kInvalidArgument,
                    at + "footprint needs 3..16 vertices, got " + std::to_string(o.footprint.size()));
    for (const auto& v : o.footprint)
      if (!Finite(v)) return Status(StatusCode::kInvalidArgument, at + "a footprint vertex is not finite");
    if (!std::isfinite(o.z_min_m) || !std::isfinite(o.z_max_m) || !std::isfinite(o.attenuation_db))
      return Status(StatusCode::kInvalidArgument, at + "a value is not finite");
    if (o.z_min_m > o.z_max_m) return Status(StatusCode::kInvalidArgument, at + "z_min_m > z_max_m");
    if (o.attenuation_db < 0) return Status(StatusCode::kInvalidArgument, at + "attenuation_db must be >= 0");
  }
  return Status::Ok();
}

int SiteRf::Blockers(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  int n = 0;
  for (const auto& w : walls_) n += CrossesWall(p, q, w) ? 1 : 0;
  for (size_t i = 0; i < obstacles_.size(); ++i) n += MayCross(i, p, q) && CrossesObstacle(p, q, obstacles_[i]) ? 1 : 0;
  return n;
}

double SiteRf::AttenuationDb(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  double db = 0;
  for (const auto& w : walls_)
    if (CrossesWall(p, q, w)) db += w.attenuation_db;
  for (size_t i = 0; i < obstacles_.size(); ++i)
    if (MayCross(i, p, q) && CrossesObstacle(p, q, obstacles_[i])) db += obstacles_[i].attenuation_db;
  return db;
}

double SiteRf::RxPowerAtDistanceDbm(double distance_m) const {
  const double d = std::max(distance_m, 1.0);
  return model_.tx_power_dbm - model_.path_loss_1m_db - 10.0 * model_.path_loss_exponent * std::log10(d);
}

double SiteRf::RxPowerDbm(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  return RxPowerAtDistanceDbm((q - p).norm()) - AttenuationDb(p, q);
}

RfLink SiteRf::Link(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  RfLink l;
  for (const auto& w : walls_)
    if (CrossesWall(p, q, w)) ++l.blockers, l.attenuation_db += w.attenuation_db;
  for (size_t i = 0; i < obstacles_.size(); ++i)
    if (MayCross(i, p, q) && CrossesObstacle(p, q, obstacles_[i])) ++l.blockers, l.attenuation_db += obstacles_[i].attenuation_db;
  l.rx_dbm = RxPowerAtDistanceDbm((q - p).norm()) - l.attenuation_db;
  return l;
}

namespace {

// Corners of the horizontal square of half-side r around p (just p for r = 0).
int Corners(const Eigen::Vector3d& p, double r, Eigen::Vector3d out[5], bool with_centre) {
  int n = 0;
  if (with_centre || r <= 0) out[n++] = p;
  if (r > 0)
    for (double sx : {-1.0, 1.0})
      for (double sy : {-1.0, 1.0}) out[n++] = p + Eigen::Vector3d(sx * r, sy * r, 0);
  return n;
}

bool ConvexFootprint(const std::vector<Eigen::Vector2d>& f) {
  int sign = 0;
  for (size_t i = 0; i < f.size(); ++i) {
    const Eigen::Vector2d& a = f[i];
    const Eigen::Vector2d& b = f[(i + 1) % f.size()];
    const Eigen::Vector2d& c = f[(i + 2) % f.size()];
    const double z = Cross(b - a, c - b);
    if (std::abs(z) < 1e-12) continue;
    const int s = z > 0 ? 1 : -1;
    if (sign != 0 && s != sign) return false;
    sign = s;
  }
  return true;
}

}  // namespace

double SiteRf::StrongestRxDbm(const Eigen::Vector3d& p, double rp, const Eigen::Vector3d& q, double rq) const {
  const double d = std::max((q - p).norm() - std::max(rp, 0.0) - std::max(rq, 0.0), 0.0);
  Eigen::Vector3d cp[5], cq[5];
  const int np = Corners(p, rp, cp, false), nq = Corners(q, rq, cq, false);
  auto blocks_all = [&](auto&& crosses) {
    for (int i = 0; i < np; ++i)
      for (int j = 0; j < nq; ++j)
        if (!crosses(cp[i], cq[j])) return false;
    return true;
  };
  // A blocker that blocks every corner link blocks the centre link too (the same convexity), so the
  // centre link is tried first.
  double att = 0;
  for (const auto& w : walls_)
    if (CrossesWall(p, q, w) &&
        blocks_all([&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return CrossesWall(a, b, w); }))
      att += w.attenuation_db;
  for (size_t i = 0; i < obstacles_.size(); ++i) {
    const RfObstacle& o = obstacles_[i];
    if (MayCross(i, p, q) && CrossesObstacle(p, q, o) && ConvexFootprint(o.footprint) &&
        blocks_all([&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return CrossesObstacle(a, b, o); }))
      att += o.attenuation_db;
  }
  return RxPowerAtDistanceDbm(d) - att;
}

double SiteRf::WeakestRxDbm(const Eigen::Vector3d& p, double rp, const Eigen::Vector3d& q, double rq) const {
  const double d = (q - p).norm() + std::max(rp, 0.0) + std::max(rq, 0.0);
  Eigen::Vector3d cp[5], cq[5];
  const int np = Corners(p, rp, cp, true), nq = Corners(q, rq, cq, true);
  auto blocks_any = [&](auto&& crosses) {
    for (int i = 0; i < np; ++i)
      for (int j = 0; j < nq; ++j)
        if (crosses(cp[i], cq[j])) return true;
    return false;
  };
  double att = 0;
  for (const auto& w : walls_)
    if (blocks_any([&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return CrossesWall(a, b, w); }))
      att += w.attenuation_db;
  for (const auto& o : obstacles_)
    if (blocks_any([&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return CrossesObstacle(a, b, o); }))
      att += o.attenuation_db;
  return RxPowerAtDistanceDbm(d) - att;
}

bool SiteRf::Heard(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  return RxPowerDbm(p, q) >= model_.sensitivity_dbm + model_.planning_margin_db;
}

bool SiteRf::Disturbs(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  return RxPowerDbm(p, q) >= model_.interference_floor_dbm - model_.planning_margin_db;
}

bool SiteRf::Captures(double want_dbm, double interference_dbm) const {
  return model_.capture && want_dbm - interference_dbm >= model_.capture_margin_db + model_.planning_margin_db;
}

double SumDbm(const std::vector<double>& dbm) {
  double mw = 0;
  for (double v : dbm) mw += std::pow(10.0, v / 10.0);
  return mw > 0 ? 10.0 * std::log10(mw) : -std::numeric_limits<double>::infinity();
}

}  // namespace uwb
