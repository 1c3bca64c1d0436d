#include "daemon/calibration/antenna_delay_solver.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "core/time/device_time.h"
#include "daemon/calibration/pair_graph.h"

namespace uwb::calibration {
namespace {

constexpr double kK = kMetresPerDeviceTick;

struct Suspect {
  int board = -1;
  double reduction = 0;
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();
};

// Displacement fit of board `i` over its pairs (see the header): chi-square reduction and delta.
Suspect DisplacementTest(int i, const std::vector<NetworkBoard>& boards, const std::vector<NetworkPair>& pairs,
                         const std::vector<double>& residual, const DelayOptions& o) {
  Suspect s;
  const int dims = o.displacement_horizontal_only ? 2 : 3;
  std::vector<size_t> mine;
  int outliers = 0;
  double chi2 = 0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (pairs[k].a != i && pairs[k].b != i) continue;
    mine.push_back(k);
    const double z = residual[k] / pairs[k].sigma_m;
    chi2 += z * z;
    if (std::fabs(z) > o.outlier_z) ++outliers;
  }
  if (outliers < o.min_outlier_pairs || int(mine.size()) < dims + 2) return s;
  Eigen::MatrixXd a(mine.size(), dims + 1);
  Eigen::VectorXd y(mine.size());
  for (size_t r = 0; r < mine.size(); ++r) {
    const NetworkPair& p = pairs[mine[r]];
    const int j = p.a == i ? p.b : p.a;
    const Eigen::Vector3d u = (boards[size_t(i)].position_m - boards[size_t(j)].position_m).normalized();
    const double w = 1.0 / p.sigma_m;
    for (int c = 0; c < dims; ++c) a(Eigen::Index(r), c) = w * u[c];
    a(Eigen::Index(r), dims) = w;
    y[Eigen::Index(r)] = w * residual[mine[r]];
  }
  const Eigen::MatrixXd n = a.transpose() * a;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(n);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return s;
  const Eigen::VectorXd x = ldlt.solve(a.transpose() * y);
  const double after = (y - a * x).squaredNorm();
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();
  for (int c = 0; c < dims; ++c) delta[c] = x[c];
  if (chi2 - after < o.suspect_fraction * chi2 || delta.norm() < o.min_displacement_m) return s;
  s.board = i;
  s.reduction = chi2 - after;
  s.delta = delta;
  return s;
}

uint16_t Proposed(uint16_t current, double d_ticks) {
  const double v = std::round(double(current) + 0.5 * d_ticks);
  return uint16_t(std::clamp(v, 0.0, 65535.0));
}

std::string Ticks(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

}  // namespace

Result<DelayCalibration> SolveAntennaDelays(const std::vector<RangeSample>& ranges,
                                            const std::vector<SurveyBoard>& survey, const DelayOptions& options) {
  DelayCalibration out;
  PairSet pooled = PoolPairs(ranges, options.pairs);
  out.rejected_samples = pooled.rejected;
  for (const RejectedSample& r : pooled.rejected) out.problems.push_back("rejected " + r.reason);

  // Boards: the survey's, then any that only appear in the ranges.
  std::map<BoardId, int> index;
  std::vector<SurveyBoard> all;
  for (const SurveyBoard& b : survey) {
    if (index.count(b.id) != 0) {
      return Status(StatusCode::kInvalidArgument, BoardName(b.id) + " appears twice in the survey");
    }
    if (b.position_m && !b.position_m->allFinite()) {
      return Status(StatusCode::kInvalidArgument, BoardName(b.id) + ": surveyed position is not finite");
    }
    index[b.id] = int(all.size());
    all.push_back(b);
  }
  for (const PairMeasurement& p : pooled.pairs) {
    for (BoardId id : {p.a, p.b}) {
      if (index.count(id) == 0) {
        index[id] = int(all.size());
        all.push_back(SurveyBoard{id, std::nullopt, 16385});
      }
    }
  }
  const int n = int(all.size());
  out.boards.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    BoardDelay& b = out.boards[size_t(i)];
    b.id = all[size_t(i)].id;
    b.current_register_ticks = all[size_t(i)].antenna_delay_ticks;
    b.proposed_register_ticks = b.current_register_ticks;
    if (!all[size_t(i)].position_m) {
      b.flags |= kFlagNoPosition;
      b.note = "no surveyed position: not estimated";
      out.problems.push_back(BoardName(b.id) + " has ranges but no surveyed position: not estimated");
    }
  }

  // Pairs between surveyed boards.
  std::vector<NetworkPair> pairs;
  std::vector<const PairMeasurement*> source;
  std::vector<int> pair_count(size_t(n), 0);
  for (const PairMeasurement& p : pooled.pairs) {
    const int a = index[p.a], b = index[p.b];
    if (!all[size_t(a)].position_m || !all[size_t(b)].position_m) continue;
    const double sigma = std::sqrt(p.sigma_m * p.sigma_m + 2 * options.survey_sigma_m * options.survey_sigma_m);
    pairs.push_back({a, b, p.range_m, sigma});
    source.push_back(&p);
    ++pair_count[size_t(a)];
    ++pair_count[size_t(b)];
    if (p.without_power > 0) {
      out.boards[size_t(a)].flags |= kFlagNoPowerCorrection;
      out.boards[size_t(b)].flags |= kFlagNoPowerCorrection;
    }
  }
  std::vector<int> active;  // board indices with at least one pair
  for (int i = 0; i < n; ++i) {
    if (pair_count[size_t(i)] > 0) {
      active.push_back(i);
    } else if (all[size_t(i)].position_m) {
      out.boards[size_t(i)].flags |= kFlagNoData;
      out.boards[size_t(i)].note = "never answered: no accepted range with any surveyed board";
      out.problems.push_back(BoardName(all[size_t(i)].id) + " never answered: no accepted range with any surveyed board");
    }
  }
  if (active.size() < 3) {
    return Status(StatusCode::kDegenerate, "delays not observable: " + std::to_string(active.size()) +
                                               " surveyed board(s) with accepted ranges, at least 3 needed");
  }
  // Graph over the active boards.
  std::vector<int> local(size_t(n), -1);
  std::vector<BoardId> active_ids;
  for (size_t k = 0; k < active.size(); ++k) {
    local[size_t(active[k])] = int(k);
    active_ids.push_back(all[size_t(active[k])].id);
  }
  std::vector<std::pair<int, int>> edges;
  for (const NetworkPair& p : pairs) edges.push_back({local[size_t(p.a)], local[size_t(p.b)]});
  const std::vector<int> comp = Components(int(active.size()), edges);
  if (*std::max_element(comp.begin(), comp.end()) > 0) {
    return Status(StatusCode::kDegenerate, "delays not observable: the pair graph is disconnected: " +
                                               DescribeComponents(comp, active_ids) +
                                               " never ranged with each other");
  }
  if (IsBipartite(int(active.size()), edges)) {
    return Status(StatusCode::kDegenerate,
                  "delays not observable: the pair graph has no odd cycle (no triangle of boards that all "
                  "ranged with each other), so one delay can rise as its neighbours' fall");
  }

  // Network: delays of the active boards free, positions at the survey.
  std::vector<NetworkBoard> net(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    net[size_t(i)].id = all[size_t(i)].id;
    if (all[size_t(i)].position_m) net[size_t(i)].position_m = *all[size_t(i)].position_m;
    net[size_t(i)].delay_free = pair_count[size_t(i)] > 0;
  }

  // Moved-anchor search on Huber solves.
  NetworkOptions huber = options.network;
  if (huber.loss == RobustLoss::kHuberThenTukey) huber.loss = RobustLoss::kHuber;
  std::vector<bool> suspect(size_t(n), false);
  std::map<int, Eigen::Vector3d> suspect_delta;
  for (int round = 0; round <= options.max_suspects; ++round) {
    Result<NetworkSolution> s = AdjustNetwork(net, pairs, huber);
    if (!s.ok()) return s.status();
    if (round == options.max_suspects) break;
    Suspect best;
    for (int i : active) {
      if (suspect[size_t(i)]) continue;
      const Suspect t = DisplacementTest(i, s->boards, pairs, s->residual_m, options);
      if (t.board >= 0 && t.reduction > best.reduction) best = t;
    }
    if (best.board < 0) break;
    suspect[size_t(best.board)] = true;
    suspect_delta[best.board] = best.delta;
    const int dims = options.displacement_horizontal_only ? 2 : 3;
    // Free its position so its error does not leak into the other boards' delays.
    for (int c = 0; c < dims; ++c) net[size_t(best.board)].position_free[size_t(c)] = true;
    net[size_t(best.board)].position_m = s->boards[size_t(best.board)].position_m + best.delta;
  }

  Result<NetworkSolution> solved = AdjustNetwork(net, pairs, options.network);
  if (!solved.ok()) {
    // A freed suspect may make the problem unobservable (too few pairs in spread directions): say so.
    return Status(solved.status().code(), std::string(solved.status().message()) +
                                              (suspect_delta.empty() ? "" : " (after freeing suspect positions)"));
  }
  const NetworkSolution& s = *solved;
  out.iterations = s.iterations;
  out.reduced_chi2 = s.dof > 0 ? s.chi2 / s.dof : 0;

  std::vector<double> sum_sq(size_t(n), 0.0);
  std::vector<int> accepted(size_t(n), 0);
  for (size_t k = 0; k < pairs.size(); ++k) {
    const NetworkPair& p = pairs[k];
    PairResidual r;
    r.a = all[size_t(p.a)].id;
    r.b = all[size_t(p.b)].id;
    r.measured_m = p.range_m;
    r.residual_m = s.residual_m[k];
    r.expected_m = p.range_m - s.residual_m[k];
    r.sigma_m = p.sigma_m;
    r.weight = s.weight[k];
    r.samples = source[k]->samples;
    out.pairs.push_back(r);
    for (int v : {p.a, p.b}) {
      BoardDelay& b = out.boards[size_t(v)];
      ++b.pairs;
      b.max_abs_residual_m = std::max(b.max_abs_residual_m, std::fabs(r.residual_m));
      if (r.weight <= 0) {
        ++b.rejected_pairs;
        b.flags |= kFlagRejectedPairs;
      } else {
        sum_sq[size_t(v)] += r.residual_m * r.residual_m;
        ++accepted[size_t(v)];
      }
    }
    if (r.weight <= 0) {
      char buf[96];
      std::snprintf(buf, sizeof buf, ": residual %+.3f m (%.1f sigma), rejected by the robust loss (NLOS?)",
                    r.residual_m, r.residual_m / r.sigma_m);
      out.problems.push_back("pair " + BoardName(r.a) + " - " + BoardName(r.b) + buf);
    }
  }
  bool complete = out.rejected_samples.empty();
  for (int i = 0; i < n; ++i) {
    BoardDelay& b = out.boards[size_t(i)];
    if (s.delay_index[size_t(i)] < 0) {
      complete = false;
      continue;
    }
    b.estimated = true;
    b.delay_error_ticks = s.boards[size_t(i)].delay_ticks;
    b.sigma_ticks = std::sqrt(s.covariance(s.delay_index[size_t(i)], s.delay_index[size_t(i)]));
    b.proposed_register_ticks = Proposed(b.current_register_ticks, b.delay_error_ticks);
    b.residual_rms_m = accepted[size_t(i)] > 0 ? std::sqrt(sum_sq[size_t(i)] / accepted[size_t(i)]) : 0;
    if (b.sigma_ticks > options.low_confidence_sigma_ticks) {
      b.flags |= kFlagLowConfidence;
      out.problems.push_back(BoardName(b.id) + ": delay sigma " + Ticks(b.sigma_ticks) + " ticks is above " +
                             Ticks(options.low_confidence_sigma_ticks));
    }
    if (b.rejected_pairs > 0) complete = false;
    if (suspect[size_t(i)]) {
      complete = false;
      b.flags |= kFlagSuspectPosition;
      b.suspected_displacement_m = s.boards[size_t(i)].position_m - *all[size_t(i)].position_m;
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "residuals show a position error of %.3f m (%+.3f, %+.3f, %+.3f): moved, or wrong survey",
                    b.suspected_displacement_m->norm(), (*b.suspected_displacement_m)[0],
                    (*b.suspected_displacement_m)[1], (*b.suspected_displacement_m)[2]);
      b.note = buf;
      out.problems.push_back(BoardName(b.id) + ": " + buf);
    }
  }
  out.complete = complete;
  return out;
}

}  // namespace uwb::calibration
