#include "daemon/calibration/self_survey.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>

#include "core/geometry/anchor_geometry.h"
#include "core/time/device_time.h"
#include "daemon/calibration/pair_graph.h"

namespace uwb::calibration {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Classical MDS: the top `dims` coordinates of the double-centred squared distance matrix.
Eigen::MatrixXd Mds(const Eigen::MatrixXd& d, int dims) {
  const Eigen::Index n = d.rows();
  const Eigen::MatrixXd j = Eigen::MatrixXd::Identity(n, n) - Eigen::MatrixXd::Constant(n, n, 1.0 / double(n));
  const Eigen::MatrixXd b = -0.5 * j * d.cwiseProduct(d) * j;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(b);
  Eigen::MatrixXd x(n, dims);
  for (int c = 0; c < dims; ++c) {
    const Eigen::Index k = n - 1 - c;  // eigenvalues ascending
    x.col(c) = es.eigenvectors().col(k) * std::sqrt(std::max(0.0, es.eigenvalues()[k]));
  }
  return x;
}

// Rigid fit (proper rotation) of the rows `idx` of x onto `t`; returns every row of x transformed,
// and the fit's sum of squared errors.
Eigen::MatrixXd Fit(const Eigen::MatrixXd& x, const std::vector<int>& idx, const Eigen::MatrixXd& t, double* sse) {
  const Eigen::Index dims = x.cols();
  Eigen::VectorXd cx = Eigen::VectorXd::Zero(dims), ct = Eigen::VectorXd::Zero(dims);
  for (size_t k = 0; k < idx.size(); ++k) {
    cx += x.row(idx[k]).transpose();
    ct += t.row(Eigen::Index(k)).transpose();
  }
  cx /= double(idx.size());
  ct /= double(idx.size());
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(dims, dims);
  for (size_t k = 0; k < idx.size(); ++k) {
    h += (x.row(idx[k]).transpose() - cx) * (t.row(Eigen::Index(k)).transpose() - ct).transpose();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::MatrixXd s = Eigen::MatrixXd::Identity(dims, dims);
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) s(dims - 1, dims - 1) = -1;
  const Eigen::MatrixXd r = svd.matrixV() * s * svd.matrixU().transpose();
  Eigen::MatrixXd out(x.rows(), dims);
  for (Eigen::Index i = 0; i < x.rows(); ++i) out.row(i) = (r * (x.row(i).transpose() - cx) + ct).transpose();
  *sse = 0;
  for (size_t k = 0; k < idx.size(); ++k) *sse += (out.row(idx[k]) - t.row(Eigen::Index(k))).squaredNorm();
  return out;
}

// Rank of the centred target points (singular values above 1e-3 of the largest, or 1 cm).
int TargetRank(const Eigen::MatrixXd& t) {
  if (t.rows() < 2) return 0;
  const Eigen::MatrixXd c = t.rowwise() - t.colwise().mean();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(c);
  const auto& sv = svd.singularValues();
  int r = 0;
  for (Eigen::Index i = 0; i < sv.size(); ++i) {
    if (sv[i] > std::max(1e-3 * sv[0], 0.01)) ++r;
  }
  return r;
}

// Chi-square increase when every solved z is held on one plane (pairs the solution accepted only,
// plain least squares). The plane: through the boards whose z is fixed (the frame anchors, known
// heights) when at least 3 of them span one, else the solution's best-fit plane. Fails when the test
// does not apply.
Result<double> PlanarChi2Increase(const NetworkSolution& s, const std::vector<NetworkPair>& pairs,
                                  const std::vector<int>& active, const NetworkOptions& options) {
  std::vector<int> fixed_z;
  for (int i : active) {
    if (!s.boards[size_t(i)].position_free[2]) fixed_z.push_back(i);
  }
  const std::vector<int>& base = fixed_z.size() >= 3 ? fixed_z : active;
  const Eigen::Index m = Eigen::Index(base.size());
  Eigen::MatrixXd pts(m, 3);
  for (Eigen::Index k = 0; k < m; ++k) pts.row(k) = s.boards[size_t(base[size_t(k)])].position_m.transpose();
  const Eigen::RowVector3d c = pts.colwise().mean();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(pts.rowwise() - c, Eigen::ComputeFullV);
  if (svd.singularValues()[1] < 1e-3 * svd.singularValues()[0]) {
    return Status(StatusCode::kFailedPrecondition, "the fixed-height boards are collinear");
  }
  const Eigen::Vector3d normal = svd.matrixV().col(2);
  if (std::fabs(normal.z()) < 0.5) return Status(StatusCode::kFailedPrecondition, "plane not horizontal-ish");
  std::vector<NetworkBoard> flat = s.boards;
  for (int i : active) {
    NetworkBoard& b = flat[size_t(i)];
    if (!b.position_free[2]) continue;
    // z on the plane at the board's x, y.
    b.position_m.z() = c.z() - (normal.x() * (b.position_m.x() - c.x()) + normal.y() * (b.position_m.y() - c.y())) / normal.z();
    b.position_free[2] = false;
  }
  std::vector<NetworkPair> kept;
  double chi2_3d = 0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (s.weight[k] <= 0) continue;
    kept.push_back(pairs[k]);
    chi2_3d += std::pow(s.residual_m[k] / pairs[k].sigma_m, 2);
  }
  NetworkOptions plain = options;
  plain.loss = RobustLoss::kNone;
  Result<NetworkSolution> f = AdjustNetwork(flat, kept, plain);
  if (!f.ok()) return f.status();
  return f->chi2 - chi2_3d;
}

std::string Metres(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f m", v);
  return buf;
}

}  // namespace

Result<SelfSurvey> SolveSelfSurvey(const std::vector<RangeSample>& ranges, const std::vector<BoardId>& boards,
                                   const SurveyConstraints& cons,
                                   const std::vector<std::pair<BoardId, double>>& delay_error_ticks,
                                   const SurveyOptions& options) {
  const bool heights_known = cons.mode == SurveyMode::kHeightsKnown;
  const int dims = heights_known ? 2 : 3;
  SelfSurvey out;
  const PairSet pooled = PoolPairs(ranges, options.pairs);
  out.rejected_samples = pooled.rejected;
  for (const RejectedSample& r : pooled.rejected) out.problems.push_back("rejected " + r.reason);

  std::map<BoardId, int> index;
  std::vector<BoardId> ids;
  for (BoardId id : boards) {
    if (index.count(id) != 0) return Status(StatusCode::kInvalidArgument, BoardName(id) + " listed twice");
    index[id] = int(ids.size());
    ids.push_back(id);
  }
  for (const PairMeasurement& p : pooled.pairs) {
    for (BoardId id : {p.a, p.b}) {
      if (index.count(id) == 0) {
        index[id] = int(ids.size());
        ids.push_back(id);
      }
    }
  }
  const int n = int(ids.size());
  auto find = [&](BoardId id, const char* what) -> Result<int> {
    auto it = index.find(id);
    if (it == index.end()) {
      return Status(StatusCode::kInvalidArgument,
                    std::string("constraint ") + what + " names " + BoardName(id) + ", which is not a board of the run");
    }
    return it->second;
  };

  // Constraint values per board.
  std::vector<std::optional<double>> height(static_cast<size_t>(n));
  std::vector<std::optional<Eigen::Vector3d>> known(static_cast<size_t>(n));
  for (const auto& [id, z] : cons.heights_m) {
    Result<int> i = find(id, "heights");
    if (!i.ok()) return i.status();
    if (!std::isfinite(z)) return Status(StatusCode::kInvalidArgument, BoardName(id) + ": height is not finite");
    height[size_t(*i)] = z;
  }
  for (const auto& [id, p] : cons.known_positions_m) {
    Result<int> i = find(id, "known_positions");
    if (!i.ok()) return i.status();
    if (!p.allFinite()) return Status(StatusCode::kInvalidArgument, BoardName(id) + ": known position is not finite");
    known[size_t(*i)] = p;
    height[size_t(*i)] = p.z();
  }
  int origin = -1, plus_x = -1, plus_y = -1;
  if (cons.origin) {
    Result<int> i = find(*cons.origin, "origin");
    if (!i.ok()) return i.status();
    origin = *i;
  }
  if (cons.plus_x) {
    Result<int> i = find(*cons.plus_x, "plus_x");
    if (!i.ok()) return i.status();
    plus_x = *i;
  }
  if (cons.plus_y) {
    Result<int> i = find(*cons.plus_y, "plus_y");
    if (!i.ok()) return i.status();
    plus_y = *i;
  }
  if ((origin >= 0 && origin == plus_x) || (plus_y >= 0 && (plus_y == origin || plus_y == plus_x))) {
    return Status(StatusCode::kInvalidArgument, "constraints: origin, plus_x and plus_y must be different boards");
  }
  if ((origin >= 0) != (plus_x >= 0)) {
    return Status(StatusCode::kInvalidArgument, "constraints: origin and plus_x go together (give both or neither)");
  }
  std::vector<double> delay(size_t(n), 0.0);
  for (const auto& [id, d] : delay_error_ticks) {
    auto it = index.find(id);
    if (it == index.end()) continue;  // a delay for a board not in this run: nothing to apply
    if (!std::isfinite(d)) return Status(StatusCode::kInvalidArgument, BoardName(id) + ": delay error is not finite");
    delay[size_t(it->second)] = d;
  }

  // Pairs and the boards that were heard.
  std::vector<NetworkPair> pairs;
  std::vector<int> pair_count(size_t(n), 0);
  for (const PairMeasurement& p : pooled.pairs) {
    const int a = index[p.a], b = index[p.b];
    pairs.push_back({a, b, p.range_m, p.sigma_m});
    ++pair_count[size_t(a)];
    ++pair_count[size_t(b)];
  }
  out.boards.resize(static_cast<size_t>(n));
  std::vector<int> active;
  for (int i = 0; i < n; ++i) {
    out.boards[size_t(i)].id = ids[size_t(i)];
    if (pair_count[size_t(i)] > 0) {
      active.push_back(i);
      continue;
    }
    out.boards[size_t(i)].flags |= kFlagNoData;
    out.boards[size_t(i)].note = "never answered: no accepted range with any other board";
    out.problems.push_back(BoardName(ids[size_t(i)]) + " never answered: not positioned");
    if (known[size_t(i)]) {
      out.boards[size_t(i)].position_m = *known[size_t(i)];  // reported as given, not estimated
    }
  }
  for (const auto& [b, what] : {std::pair{origin, "origin"}, std::pair{plus_x, "plus_x"}, std::pair{plus_y, "plus_y"}}) {
    if (b >= 0 && pair_count[size_t(b)] == 0) {
      return Status(StatusCode::kDegenerate, std::string("frame not fixed: the ") + what + " board " +
                                                 BoardName(ids[size_t(b)]) + " never answered");
    }
  }
  const size_t need = heights_known ? 3 : 4;
  if (active.size() < need) {
    return Status(StatusCode::kDegenerate, "self-survey needs at least " + std::to_string(need) +
                                               " boards with ranges " + (heights_known ? "(heights known)" : "(3-D)") +
                                               ", got " + std::to_string(active.size()));
  }
  if (heights_known) {
    for (int i : active) {
      if (!height[size_t(i)]) {
        return Status(StatusCode::kInvalidArgument, BoardName(ids[size_t(i)]) +
                                                        " has no height: the heights-known mode needs every board's height");
      }
    }
  }
  const int m = int(active.size());
  std::vector<int> local(size_t(n), -1);
  std::vector<BoardId> active_ids;
  for (int k = 0; k < m; ++k) {
    local[size_t(active[size_t(k)])] = k;
    active_ids.push_back(ids[size_t(active[size_t(k)])]);
  }
  std::vector<std::pair<int, int>> edges;
  for (const NetworkPair& p : pairs) edges.push_back({local[size_t(p.a)], local[size_t(p.b)]});
  const std::vector<int> comp = Components(m, edges);
  if (*std::max_element(comp.begin(), comp.end()) > 0) {
    return Status(StatusCode::kDegenerate, "positions not observable: the pair graph is disconnected: " +
                                               DescribeComponents(comp, active_ids) + " never ranged with each other");
  }

  // Distances corrected for the delays, completed by shortest paths.
  Eigen::MatrixXd dist = Eigen::MatrixXd::Constant(m, m, kInf);
  for (int k = 0; k < m; ++k) dist(k, k) = 0;
  for (const NetworkPair& p : pairs) {
    const double r = std::max(0.0, p.range_m - 0.5 * kMetresPerDeviceTick * (delay[size_t(p.a)] + delay[size_t(p.b)]));
    const int a = local[size_t(p.a)], b = local[size_t(p.b)];
    dist(a, b) = dist(b, a) = r;
  }
  for (int k = 0; k < m; ++k) {
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < m; ++j) dist(i, j) = std::min(dist(i, j), dist(i, k) + dist(k, j));
    }
  }
  auto zof = [&](int i) { return height[size_t(i)].value_or(0.0); };
  Eigen::MatrixXd work = dist;
  if (heights_known) {
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < m; ++j) {
        const double dz = zof(active[size_t(i)]) - zof(active[size_t(j)]);
        work(i, j) = std::sqrt(std::max(0.0, dist(i, j) * dist(i, j) - dz * dz));
      }
    }
  }
  const Eigen::MatrixXd shape = Mds(work, dims);
  // Geometry check on the MDS shape (rotation-invariant): names collinear / coplanar layouts.
  {
    std::vector<Vector3> pts;
    for (int k = 0; k < m; ++k) {
      const double z = heights_known ? zof(active[size_t(k)]) : shape(k, 2);
      pts.push_back(Vector3(Scalar(shape(k, 0)), Scalar(shape(k, 1)), Scalar(z)));
    }
    Result<AnchorFrame> g = AnalyzeAnchorGeometry(pts.data(), pts.size(), heights_known, Scalar(options.min_spread_ratio));
    if (!g.ok()) {
      std::string msg = g.status().message();
      const std::string prefix = "multilateration: ";
      if (msg.rfind(prefix, 0) == 0) msg = msg.substr(prefix.size());
      return Status(StatusCode::kDegenerate, "self-survey geometry degenerate: " + msg);
    }
  }

  // Target points of the frame.
  const double z0 = origin >= 0 ? zof(origin) : 0.0;
  auto frame_z = [&](int b) { return height[size_t(b)].value_or(z0); };
  std::vector<int> tidx;
  std::vector<Eigen::VectorXd> tval;
  auto add_target = [&](int b, const Eigen::Vector3d& p) {
    if (b < 0 || local[size_t(b)] < 0) return;
    for (int t : tidx) {
      if (t == local[size_t(b)]) return;
    }
    tidx.push_back(local[size_t(b)]);
    tval.push_back(p.head(dims));
  };
  for (int i : active) {
    if (known[size_t(i)]) add_target(i, *known[size_t(i)]);
  }
  if (origin >= 0) {
    const double dox = work(local[size_t(origin)], local[size_t(plus_x)]);
    const double zo = heights_known ? zof(origin) : frame_z(origin);
    const double zx = heights_known ? zof(plus_x) : frame_z(plus_x);
    const double hx = heights_known ? dox : std::sqrt(std::max(0.0, dox * dox - (zx - zo) * (zx - zo)));
    add_target(origin, Eigen::Vector3d(0, 0, zo));
    add_target(plus_x, Eigen::Vector3d(hx, 0, zx));
    if (plus_y >= 0) {
      const double doy = work(local[size_t(origin)], local[size_t(plus_y)]);
      const double dxy = work(local[size_t(plus_x)], local[size_t(plus_y)]);
      const double zy = heights_known ? zof(plus_y) : frame_z(plus_y);
      // Horizontal distances of plus_y to the two (3-D: remove the z differences first).
      const double ho = heights_known ? doy : std::sqrt(std::max(0.0, doy * doy - (zy - zo) * (zy - zo)));
      const double hxy = heights_known ? dxy : std::sqrt(std::max(0.0, dxy * dxy - (zy - zx) * (zy - zx)));
      const double xy = hx > 0 ? (ho * ho - hxy * hxy + hx * hx) / (2 * hx) : 0.0;
      add_target(plus_y, Eigen::Vector3d(xy, std::sqrt(std::max(0.0, ho * ho - xy * xy)), zy));
    }
  }
  Eigen::MatrixXd targets(Eigen::Index(tidx.size()), dims);
  for (size_t k = 0; k < tidx.size(); ++k) targets.row(Eigen::Index(k)) = tval[k].transpose();
  const int rank = TargetRank(targets);
  if (rank < dims - 1) {
    return Status(StatusCode::kInvalidArgument,
                  "frame not fixed: give origin and plus_x boards, or known positions of at least " +
                      std::to_string(dims) + " boards not on one line");
  }
  if (heights_known && rank < 2) {
    return Status(StatusCode::kInvalidArgument,
                  "frame not fixed: the mirror y -> -y is free; name a plus_y board or give a known position off "
                  "the x axis");
  }
  Eigen::MatrixXd mirrored = shape;
  mirrored.col(0) *= -1;
  double sse_a = 0, sse_b = 0;
  const Eigen::MatrixXd fit_a = Fit(shape, tidx, targets, &sse_a);
  const Eigen::MatrixXd fit_b = Fit(mirrored, tidx, targets, &sse_b);
  const Eigen::MatrixXd* chosen = sse_a <= sse_b ? &fit_a : &fit_b;
  if (!heights_known && rank < 3) {
    // The mirror through the frame plane: other known heights decide, else the hint.
    double err_a = 0, err_b = 0;
    int others = 0;
    for (int k = 0; k < m; ++k) {
      const int i = active[size_t(k)];
      if (!height[size_t(i)] || std::find(tidx.begin(), tidx.end(), k) != tidx.end()) continue;
      ++others;
      err_a += std::pow(fit_a(k, 2) - *height[size_t(i)], 2);
      err_b += std::pow(fit_b(k, 2) - *height[size_t(i)], 2);
    }
    if (others > 0) {
      chosen = err_a <= err_b ? &fit_a : &fit_b;
    } else {
      double mean_a = 0, mean_b = 0;
      for (int k = 0; k < m; ++k) {
        mean_a += fit_a(k, 2) - z0;
        mean_b += fit_b(k, 2) - z0;
      }
      const bool a_below = mean_a < mean_b;
      chosen = (a_below == cons.others_below_frame_plane) ? &fit_a : &fit_b;
      out.mirror_from_hint = true;
      out.problems.push_back(std::string("3-D mirror through the frame plane chosen by the hint: other anchors ") +
                             (cons.others_below_frame_plane ? "below" : "above") + " it");
    }
  }

  // Network with the constrained coordinates fixed.
  std::vector<NetworkBoard> net(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    NetworkBoard& b = net[size_t(i)];
    b.id = ids[size_t(i)];
    b.delay_ticks = delay[size_t(i)];
    if (local[size_t(i)] < 0) continue;
    const int k = local[size_t(i)];
    b.position_m.x() = (*chosen)(k, 0);
    b.position_m.y() = (*chosen)(k, 1);
    b.position_m.z() = heights_known ? zof(i) : (*chosen)(k, 2);
    b.position_free = {true, true, !heights_known};
    if (height[size_t(i)]) {
      b.position_m.z() = *height[size_t(i)];
      b.position_free[2] = false;
    }
    if (i == origin) {
      b.position_m.x() = b.position_m.y() = 0;
      b.position_free[0] = b.position_free[1] = false;
    }
    if (i == plus_x) {
      b.position_m.y() = 0;
      b.position_free[1] = false;
    }
    if (!heights_known && (i == origin || i == plus_x || i == plus_y)) {
      b.position_m.z() = frame_z(i);
      b.position_free[2] = false;
    }
    if (known[size_t(i)]) {
      b.position_m = *known[size_t(i)];
      b.position_free = {false, false, false};
    }
  }
  Result<NetworkSolution> solved = AdjustNetwork(net, pairs, options.network);
  if (!solved.ok()) return solved.status();
  const NetworkSolution& s = *solved;
  if (s.tukey_fell_back) {
    out.problems.push_back("rejecting the outlying pairs would leave a board without any: they are down-weighted "
                           "(Huber) instead; check the pairs with the largest residuals");
  }
  if (!heights_known) {
    // Heights are observable only if the anchors leave a plane by more than the ranges resolve (the
    // MDS shape of completed distances can fake a third dimension, so the check above is not enough).
    // Test: refit with every solved z held on the solution's best plane; if that costs less chi-square
    // than the quantile_z quantile of chi-square(free heights), the data are as coplanar as not.
    Result<double> dchi2 = PlanarChi2Increase(s, pairs, active, options.network);
    if (dchi2.ok()) {
      int free_z = 0;
      for (int i : active) free_z += s.position_index[size_t(i)][2] >= 0 ? 1 : 0;
      const double k = free_z;
      const double t = 1.0 - 2.0 / (9.0 * k) + options.coplanar_quantile_z * std::sqrt(2.0 / (9.0 * k));
      const double quantile = k * t * t * t;  // Wilson-Hilferty
      if (*dchi2 < quantile) {
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      " (holding the %d solved heights on one plane costs chi-square %.1f, below the %.1f an "
                      "off-plane layout would cost)",
                      free_z, *dchi2, quantile);
        return Status(StatusCode::kDegenerate,
                      std::string("self-survey geometry degenerate: anchors coplanar: 3-D cannot fix the heights; give "
                                  "them (heights-known mode)") + buf);
      }
    }
  }
  if (plus_x >= 0 && s.boards[size_t(plus_x)].position_m.x() <= 0) {
    return Status(StatusCode::kNotConverged, "solution puts the plus_x board " + BoardName(ids[size_t(plus_x)]) +
                                                 " at x <= 0 (a mirrored local minimum)");
  }
  if (plus_y >= 0 && s.boards[size_t(plus_y)].position_m.y() <= 0) {
    return Status(StatusCode::kNotConverged, "solution puts the plus_y board " + BoardName(ids[size_t(plus_y)]) +
                                                 " at y <= 0 (a mirrored local minimum)");
  }

  std::vector<double> sum_sq(size_t(n), 0.0);
  std::vector<int> accepted(size_t(n), 0);
  for (size_t k = 0; k < pairs.size(); ++k) {
    for (int v : {pairs[k].a, pairs[k].b}) {
      BoardPosition& b = out.boards[size_t(v)];
      ++b.pairs;
      if (s.weight[k] <= 0) {
        ++b.rejected_pairs;
        b.flags |= kFlagRejectedPairs;
      } else {
        sum_sq[size_t(v)] += s.residual_m[k] * s.residual_m[k];
        ++accepted[size_t(v)];
      }
    }
    if (s.weight[k] <= 0) {
      out.problems.push_back("pair " + BoardName(ids[size_t(pairs[k].a)]) + " - " + BoardName(ids[size_t(pairs[k].b)]) +
                             ": residual " + Metres(s.residual_m[k]) + ", rejected by the robust loss (NLOS?)");
    }
  }
  bool complete = out.rejected_samples.empty();
  for (int i = 0; i < n; ++i) {
    BoardPosition& b = out.boards[size_t(i)];
    if (local[size_t(i)] < 0) {
      complete = false;
      continue;
    }
    b.estimated = true;
    b.position_m = s.boards[size_t(i)].position_m;
    int free = 0;
    for (int c = 0; c < 3; ++c) {
      const int ic = s.position_index[size_t(i)][size_t(c)];
      if (ic < 0) continue;
      ++free;
      for (int c2 = 0; c2 < 3; ++c2) {
        const int ic2 = s.position_index[size_t(i)][size_t(c2)];
        if (ic2 >= 0) b.covariance_m2(c, c2) = s.covariance(ic, ic2);
      }
    }
    b.residual_rms_m = accepted[size_t(i)] > 0 ? std::sqrt(sum_sq[size_t(i)] / accepted[size_t(i)]) : 0;
    if (free == 0) b.flags |= kFlagFixed;
    if (b.rejected_pairs > 0) complete = false;
    if (free > 0 && accepted[size_t(i)] <= free) {
      b.flags |= kFlagFewPairs;
      b.note = std::to_string(accepted[size_t(i)]) + " accepted pair(s) for " + std::to_string(free) +
               " free coordinate(s): no redundancy, a mirror position fits as well";
      out.problems.push_back(BoardName(b.id) + ": " + b.note);
    }
    const double worst = std::sqrt(std::max(0.0, b.covariance_m2.diagonal().maxCoeff()));
    if (worst > options.low_confidence_sigma_m) {
      b.flags |= kFlagLowConfidence;
      out.problems.push_back(BoardName(b.id) + ": position sigma " + Metres(worst) + " above " +
                             Metres(options.low_confidence_sigma_m));
    }
  }
  out.complete = complete;
  return out;
}

}  // namespace uwb::calibration
