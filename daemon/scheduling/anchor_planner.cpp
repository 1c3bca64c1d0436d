#include "daemon/scheduling/anchor_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/geometry/multilateration.h"

namespace uwb {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// MultilaterationOptions::min_anchor_spread_ratio, the ratio ComputeDop checks.
const double kMinAnchorSpreadRatio = static_cast<double>(MultilaterationOptions{}.min_anchor_spread_ratio);

Status Bad(const std::string& what) { return Status(StatusCode::kInvalidArgument, what); }

Status CheckGoal(const CoverageGoal& g) {
  if (g.min_anchors < 3 || g.min_anchors > 32)
    return Bad("goal: min_anchors must be 3..32, got " + std::to_string(g.min_anchors));
  if (std::isnan(g.max_hdop) || g.max_hdop <= 0)
    return Bad("goal: max_hdop must be > 0, got " + std::to_string(g.max_hdop));
  if (std::isnan(g.max_range_m) || g.max_range_m <= 0)
    return Bad("goal: max_range_m must be > 0, got " + std::to_string(g.max_range_m));
  return Status::Ok();
}

Status CheckPoints(const std::vector<Eigen::Vector3d>& v, const char* what) {
  for (size_t i = 0; i < v.size(); ++i)
    if (!v[i].allFinite()) return Bad(std::string(what) + "[" + std::to_string(i) + "]: not finite");
  return Status::Ok();
}

// Free-space distance beyond which no link is Heard (m), capped by the goal's max_range_m: the
// pre-filter of every link check (Covers also checks the goal's cap exactly).
double HearingRangeM(const SiteRf& rf, const CoverageGoal& g) {
  const RfModel& m = rf.model();
  const double budget_db = m.tx_power_dbm - m.path_loss_1m_db - (m.sensitivity_dbm + m.planning_margin_db);
  const double budget_m = budget_db < 0 ? 1.0  // RxPowerAtDistance is flat below 1 m
                                        : std::pow(10.0, budget_db / (10.0 * m.path_loss_exponent)) * (1 + 1e-9);
  return std::min(budget_m, g.max_range_m);
}

// Heard in LOS: SiteRf::LineOfSight and SiteRf::Heard (in LOS the attenuation is 0, so Heard is the
// free-space budget at the distance).
bool Covers(const SiteRf& rf, double range_m, const Eigen::Vector3d& anchor, const Eigen::Vector3d& point) {
  const double d = (point - anchor).norm();
  if (d > range_m) return false;  // range_m includes the goal's max_range_m
  if (rf.RxPowerAtDistanceDbm(d) < rf.model().sensitivity_dbm + rf.model().planning_margin_db) return false;
  return rf.LineOfSight(anchor, point);
}

bool Meets(int count, double hdop, const CoverageGoal& g) {
  return count >= g.min_anchors && (std::isinf(g.max_hdop) || hdop <= g.max_hdop);
}

// Sums of one point over the anchors it hears: the fixed-height information (horizontal unit
// range rows) and the anchors' position moments (for ComputeDop's anchor-spread check: anchors
// collinear in xy give no fixed-height fix, core/geometry/anchor_geometry.cpp).
struct Info {
  int count = 0;
  double sxx = 0, sxy = 0, syy = 0;           // sum of u u^T (horizontal)
  double mx = 0, my = 0, mz = 0;              // sum of anchor positions
  double mxx = 0, mxy = 0, myy = 0, mzz = 0;  // sum of their squares / products
  double Hdop() const {
    if (count < 3) return kInf;
    // AnalyzeAnchorGeometry's fixed-height test: the xy scatter normalised by the 3-D spread.
    const double n = count;
    const double cx = mx / n, cy = my / n, cz = mz / n;
    const double vxx = mxx / n - cx * cx, vxy = mxy / n - cx * cy, vyy = myy / n - cy * cy;
    const double spread2 = vxx + vyy + (mzz / n - cz * cz);
    if (!(spread2 > 1e-6)) return kInf;
    const double a = vxx / spread2, b = vxy / spread2, c = vyy / spread2;
    const double mean = 0.5 * (a + c), disc = std::sqrt(std::max(0.0, 0.25 * (a - c) * (a - c) + b * b));
    const double ev1 = mean + disc, ev0 = mean - disc;
    if (!(ev1 > 1e-6)) return kInf;
    if (std::sqrt(std::max(ev0, 0.0) / ev1) < kMinAnchorSpreadRatio) return kInf;
    return HdopFromInformation(sxx, sxy, syy);
  }
};

struct Entry {
  uint32_t point;
  double ux, uy;  // horizontal components of the unit range row (point - anchor) / |point - anchor|
};

// Adds (sign +1) or removes (-1) the anchor at `a` whose row at the point is `e`.
Info Add(Info s, const Entry& e, const Eigen::Vector3d& a, double sign) {
  s.count += sign > 0 ? 1 : -1;
  s.sxx += sign * e.ux * e.ux;
  s.sxy += sign * e.ux * e.uy;
  s.syy += sign * e.uy * e.uy;
  s.mx += sign * a.x();
  s.my += sign * a.y();
  s.mz += sign * a.z();
  s.mxx += sign * a.x() * a.x();
  s.mxy += sign * a.x() * a.y();
  s.myy += sign * a.y() * a.y();
  s.mzz += sign * a.z() * a.z();
  return s;
}

// How far a point is from its goal: 0 when it meets it; else 1 (the point is not covered) + the
// anchors missing below min_anchors + an HDOP term 1 - max_hdop / hdop in [0, 1) (1 when there is
// no fix). Every term only falls as anchors are added and the HDOP term falls strictly with the
// HDOP, so the greedy step always sees the gain of an anchor that improves a point's geometry, and
// a point that becomes covered is worth at least 1.
double Deficit(const Info& s, const CoverageGoal& g) {
  const double h = s.Hdop();
  if (Meets(s.count, h, g)) return 0;
  double d = 1 + std::max(0, g.min_anchors - s.count);
  if (!std::isinf(g.max_hdop)) d += std::isinf(h) ? 1.0 : std::max(0.0, 1.0 - g.max_hdop / h);
  return d;
}

// The anchor's column of the coverage matrix over `points`.
std::vector<Entry> Column(const SiteRf& rf, double range_m, const Eigen::Vector3d& a,
                          const std::vector<Eigen::Vector3d>& points) {
  std::vector<Entry> col;
  for (size_t p = 0; p < points.size(); ++p) {
    if (!Covers(rf, range_m, a, points[p])) continue;
    const Eigen::Vector3d diff = points[p] - a;
    const double d = diff.norm();
    if (d < 1e-3) continue;  // on top of the anchor: ComputeDop skips it too
    col.push_back({static_cast<uint32_t>(p), diff.x() / d, diff.y() / d});
  }
  return col;
}

}  // namespace

double HdopFromInformation(double sxx, double sxy, double syy) {
  const double det = sxx * syy - sxy * sxy;
  const double tr = sxx + syy;
  if (!(tr > 0) || !(det > 1e-9 * tr * tr)) return kInf;
  return std::sqrt(tr / det);
}

Result<std::vector<Eigen::Vector3d>> GenerateCandidates(const SiteBounds& floor, const SiteRf& rf,
                                                        const CandidateSpec& spec) {
  if (!floor.has_floor()) return Bad("candidates: the floor has no polygon");
  if (Status st = floor.Validate(); !st.ok()) return Status(st.code(), "candidates: floor: " + std::string(st.message()));
  if (!std::isfinite(spec.mounting_height_m)) return Bad("candidates: mounting_height_m not finite");
  if (!(spec.outline_spacing_m > 0) || !std::isfinite(spec.outline_spacing_m))
    return Bad("candidates: outline_spacing_m must be > 0");
  if (!(spec.outline_inset_m >= 0) || !std::isfinite(spec.outline_inset_m))
    return Bad("candidates: outline_inset_m must be >= 0");
  if (!(spec.obstacle_face_spacing_m > 0) || !std::isfinite(spec.obstacle_face_spacing_m))
    return Bad("candidates: obstacle_face_spacing_m must be > 0");
  if (!(spec.obstacle_face_offset_m >= 0) || !std::isfinite(spec.obstacle_face_offset_m))
    return Bad("candidates: obstacle_face_offset_m must be >= 0");
  std::vector<Eigen::Vector3d> out;
  auto push = [&](const Eigen::Vector3d& p) {
    for (const auto& q : out)
      if ((q - p).norm() < 0.01) return;
    out.push_back(p);
  };
  if (spec.on_outline) {
    const size_t n = floor.vertex_count;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d a = floor.vertices[i].cast<double>();
      const Eigen::Vector2d b = floor.vertices[(i + 1) % n].cast<double>();
      const double len = (b - a).norm();
      if (len < 1e-6) continue;
      const Eigen::Vector2d dir = (b - a) / len;
      Eigen::Vector2d normal(-dir.y(), dir.x());
      const Eigen::Vector2d mid = 0.5 * (a + b);
      if (!floor.ContainsFloor((mid + 1e-3 * normal).cast<Scalar>())) normal = -normal;
      const double inset = std::min(spec.outline_inset_m, len / 2);
      for (double s = 0; s < len - 1e-9; s += spec.outline_spacing_m) {
        const double t = std::clamp(s, inset, len - inset);
        const Eigen::Vector2d p = a + dir * t + normal * spec.outline_inset_m;
        push({p.x(), p.y(), spec.mounting_height_m});
      }
    }
  }
  if (spec.on_obstacle_faces) {
    for (const RfObstacle& o : rf.obstacles()) {
      const size_t n = o.footprint.size();
      if (n < 3) continue;  // SiteRf::Validate refuses it; nothing to mount on
      // The footprint's winding decides which side of an edge is outside.
      double area2 = 0;
      for (size_t i = 0; i < n; ++i) {
        const Eigen::Vector2d& a = o.footprint[i];
        const Eigen::Vector2d& b = o.footprint[(i + 1) % n];
        area2 += a.x() * b.y() - b.x() * a.y();
      }
      for (size_t i = 0; i < n; ++i) {
        const Eigen::Vector2d a = o.footprint[i];
        const Eigen::Vector2d b = o.footprint[(i + 1) % n];
        const double len = (b - a).norm();
        if (len < 1e-6) continue;
        const Eigen::Vector2d dir = (b - a) / len;
        // Outward normal: right of the edge for a counter-clockwise footprint.
        const Eigen::Vector2d out_n = area2 > 0 ? Eigen::Vector2d(dir.y(), -dir.x()) : Eigen::Vector2d(-dir.y(), dir.x());
        const int steps = std::max(1, static_cast<int>(std::ceil(len / spec.obstacle_face_spacing_m - 1e-9)));
        for (int k = 0; k < steps; ++k) {
          // Centres of `steps` equal pieces of the face, so a face gets at least one candidate.
          const Eigen::Vector2d p = a + dir * (len * (k + 0.5) / steps) + out_n * spec.obstacle_face_offset_m;
          if (!floor.ContainsFloor(p.cast<Scalar>())) continue;
          const Eigen::Vector3d c(p.x(), p.y(), spec.mounting_height_m);
          bool inside = false;
          for (const RfObstacle& other : rf.obstacles()) inside = inside || CrossesObstacle(c, c, other);
          if (!inside) push(c);
        }
      }
    }
  }
  if (spec.on_wall_faces) {
    for (const RfWall& w : rf.walls()) {
      const double len = (w.b - w.a).norm();
      if (len < 1e-6) continue;
      const Eigen::Vector2d dir = (w.b - w.a) / len;
      const Eigen::Vector2d left(-dir.y(), dir.x());
      const int steps = std::max(1, static_cast<int>(std::ceil(len / spec.obstacle_face_spacing_m - 1e-9)));
      for (double side : {1.0, -1.0}) {
        for (int k = 0; k < steps; ++k) {
          const Eigen::Vector2d p = w.a + dir * (len * (k + 0.5) / steps) + side * left * spec.obstacle_face_offset_m;
          if (!floor.ContainsFloor(p.cast<Scalar>())) continue;
          const Eigen::Vector3d c(p.x(), p.y(), spec.mounting_height_m);
          bool inside = false;
          for (const RfObstacle& o : rf.obstacles()) inside = inside || CrossesObstacle(c, c, o);
          if (!inside) push(c);
        }
      }
    }
  }
  for (size_t i = 0; i < spec.columns.size(); ++i) {
    if (!spec.columns[i].allFinite()) return Bad("candidates: columns[" + std::to_string(i) + "]: not finite");
    push({spec.columns[i].x(), spec.columns[i].y(), spec.mounting_height_m});
  }
  for (size_t i = 0; i < spec.explicit_points.size(); ++i) {
    if (!spec.explicit_points[i].allFinite())
      return Bad("candidates: points[" + std::to_string(i) + "]: not finite");
    push(spec.explicit_points[i]);
  }
  return out;
}

Result<std::vector<Eigen::Vector3d>> EvaluationGrid(const SiteBounds& floor, const SiteRf& rf,
                                                    double grid_spacing_m, double tag_height_m) {
  if (!floor.has_floor()) return Bad("grid: the floor has no polygon");
  if (Status st = floor.Validate(); !st.ok()) return Status(st.code(), "grid: floor: " + std::string(st.message()));
  if (!(grid_spacing_m > 0) || !std::isfinite(grid_spacing_m)) return Bad("grid: spacing must be > 0");
  if (!std::isfinite(tag_height_m)) return Bad("grid: tag height not finite");
  Eigen::Vector2d lo(kInf, kInf), hi(-kInf, -kInf);
  for (size_t i = 0; i < floor.vertex_count; ++i) {
    lo = lo.cwiseMin(floor.vertices[i].cast<double>());
    hi = hi.cwiseMax(floor.vertices[i].cast<double>());
  }
  const double nx = std::ceil((hi.x() - lo.x()) / grid_spacing_m);
  const double ny = std::ceil((hi.y() - lo.y()) / grid_spacing_m);
  if (nx * ny > 1e6)
    return Status(StatusCode::kOutOfRange, "grid: more than 1000000 points (" + std::to_string(nx * ny) +
                                               "); use a larger spacing");
  std::vector<Eigen::Vector3d> out;
  for (int j = 0; j < static_cast<int>(ny); ++j) {
    for (int i = 0; i < static_cast<int>(nx); ++i) {
      const Eigen::Vector3d p(lo.x() + (i + 0.5) * grid_spacing_m, lo.y() + (j + 0.5) * grid_spacing_m, tag_height_m);
      if (!floor.ContainsFloor(p.head<2>().cast<Scalar>())) continue;
      bool inside = false;
      for (const RfObstacle& o : rf.obstacles()) inside = inside || CrossesObstacle(p, p, o);
      if (!inside) out.push_back(p);
    }
  }
  return out;
}

Result<CoverageReport> EvaluateCoverage(const SiteRf& rf, const std::vector<Eigen::Vector3d>& anchors,
                                        const std::vector<Eigen::Vector3d>& points, const CoverageGoal& goal) {
  if (Status st = CheckGoal(goal); !st.ok()) return st;
  if (Status st = rf.Validate(); !st.ok()) return st;
  if (Status st = CheckPoints(anchors, "anchors"); !st.ok()) return st;
  if (Status st = CheckPoints(points, "points"); !st.ok()) return st;
  const double range_m = HearingRangeM(rf, goal);
  CoverageReport rep;
  rep.points.reserve(points.size());
  rep.min_los_anchors = points.empty() ? 0 : std::numeric_limits<int>::max();
  std::vector<Vector3> seen;
  for (const Eigen::Vector3d& p : points) {
    seen.clear();
    for (const Eigen::Vector3d& a : anchors)
      if (Covers(rf, range_m, a, p)) seen.push_back(a.cast<Scalar>());
    PointCoverage pc;
    pc.position = p;
    pc.los_anchors = static_cast<int>(seen.size());
    const Result<DilutionOfPrecision> dop = ComputeDop(seen.data(), seen.size(), p.cast<Scalar>(), true);
    pc.hdop = dop.ok() ? static_cast<double>(dop->hdop) : kInf;  // kDegenerate: no fix here
    pc.meets_goal = Meets(pc.los_anchors, pc.hdop, goal);
    rep.meeting_goal += pc.meets_goal ? 1 : 0;
    rep.worst_hdop = std::max(rep.worst_hdop, pc.hdop);
    rep.min_los_anchors = std::min(rep.min_los_anchors, pc.los_anchors);
    rep.points.push_back(pc);
  }
  rep.share = points.empty() ? 1.0 : static_cast<double>(rep.meeting_goal) / static_cast<double>(points.size());
  return rep;
}

Result<PlanResult> PlanAnchors(const PlanRequest& req) {
  if (Status st = CheckGoal(req.goal); !st.ok()) return st;
  if (Status st = req.rf.Validate(); !st.ok()) return st;
  if (Status st = CheckPoints(req.candidates, "candidates"); !st.ok()) return st;
  if (Status st = CheckPoints(req.keep, "keep"); !st.ok()) return st;
  if (Status st = CheckPoints(req.points, "points"); !st.ok()) return st;
  if (req.candidates.size() > 100000) return Bad("more than 100000 candidates");
  if (req.points.size() > 0xffffffffu) return Bad("too many points");
  const auto progress = [&](const char* stage, double f) {
    if (req.progress) req.progress(stage, f);
  };
  const CoverageGoal& goal = req.goal;
  const double range_m = HearingRangeM(req.rf, req.goal);
  const size_t np = req.points.size();

  // 1. Coverage matrix (candidates and kept anchors), once.
  const size_t nc = req.candidates.size();
  std::vector<std::vector<Entry>> cols(nc);
  std::vector<Info> state(np);
  for (size_t c = 0; c < nc; ++c) {
    cols[c] = Column(req.rf, range_m, req.candidates[c], req.points);
    if (c % 16 == 0) progress("coverage matrix", static_cast<double>(c) / static_cast<double>(nc));
  }
  for (const Eigen::Vector3d& k : req.keep)
    for (const Entry& e : Column(req.rf, range_m, k, req.points)) state[e.point] = Add(state[e.point], e, k, 1);
  progress("coverage matrix", 1.0);

  // 2. Reachable: met with everything mounted (adding anchors never raises the HDOP).
  PlanResult res;
  std::vector<Info> all = state;
  for (size_t c = 0; c < nc; ++c)
    for (const Entry& e : cols[c]) all[e.point] = Add(all[e.point], e, req.candidates[c], 1);
  std::vector<char> target(np, 0);
  for (size_t p = 0; p < np; ++p) {
    if (!Meets(all[p].count, all[p].Hdop(), goal)) res.unreachable.push_back(p);
    else target[p] = Meets(state[p].count, state[p].Hdop(), goal) ? 0 : 1;
  }
  std::vector<double> deficit(np, 0);
  size_t unmet = 0;
  for (size_t p = 0; p < np; ++p) {
    deficit[p] = Deficit(state[p], goal);
    unmet += target[p];
  }

  // 3. Greedy by marginal gain.
  const size_t unmet0 = std::max<size_t>(unmet, 1);
  std::vector<char> mounted(nc, 0);
  std::vector<size_t> order;
  while (unmet > 0) {
    double best_gain = 1e-9;
    size_t best = nc;
    for (size_t c = 0; c < nc; ++c) {
      if (mounted[c]) continue;
      double gain = 0;
      for (const Entry& e : cols[c])
        if (target[e.point]) gain += deficit[e.point] - Deficit(Add(state[e.point], e, req.candidates[c], 1), goal);
      if (gain > best_gain) {
        best_gain = gain;
        best = c;
      }
    }
    if (best == nc) break;  // no candidate helps any more (cannot happen for reachable points)
    mounted[best] = 1;
    order.push_back(best);
    for (const Entry& e : cols[best]) {
      Info& s = state[e.point];
      s = Add(s, e, req.candidates[best], 1);
      deficit[e.point] = Deficit(s, goal);
      if (target[e.point] && Meets(s.count, s.Hdop(), goal)) {
        target[e.point] = 0;
        --unmet;
      }
    }
    progress("greedy", 1.0 - static_cast<double>(unmet) / static_cast<double>(unmet0));
  }
  res.greedy_mounted = order.size();

  // 4. Pruning: drop an anchor when every point it serves keeps its goal without it.
  for (bool changed = true; changed;) {
    changed = false;
    for (size_t i = order.size(); i-- > 0;) {
      const size_t c = order[i];
      bool removable = true;
      for (const Entry& e : cols[c]) {
        const Info& s = state[e.point];
        if (!Meets(s.count, s.Hdop(), goal)) continue;
        const Info without = Add(s, e, req.candidates[c], -1);
        if (!Meets(without.count, without.Hdop(), goal)) {
          removable = false;
          break;
        }
      }
      if (!removable) continue;
      for (const Entry& e : cols[c]) state[e.point] = Add(state[e.point], e, req.candidates[c], -1);
      order.erase(order.begin() + static_cast<std::ptrdiff_t>(i));
      ++res.pruned;
      changed = true;
    }
    progress("pruning", 1.0);
  }

  res.anchors = req.keep;
  res.kept = req.keep.size();
  for (size_t c : order) res.anchors.push_back(req.candidates[c]);
  progress("evaluation", 0.0);
  Result<CoverageReport> cov = EvaluateCoverage(req.rf, res.anchors, req.points, goal);
  if (!cov.ok()) return cov.status();
  res.coverage = std::move(*cov);
  progress("evaluation", 1.0);
  return res;
}

}  // namespace uwb
