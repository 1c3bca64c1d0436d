#include "daemon/calibration/antenna_delay_solver.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>

#include "core/time/device_time.h"
#include "daemon/calibration/pair_graph.h"

namespace uwb::calibration {
namespace {

// Number of a board's pairs whose residual is beyond outlier_z sigmas.
int OutlierPairs(int i, const std::vector<NetworkPair>& pairs, const std::vector<double>& residual, double outlier_z) {
  int n = 0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if ((pairs[k].a == i || pairs[k].b == i) && std::fabs(residual[k] / pairs[k].sigma_m) > outlier_z) ++n;
  }
  return n;
}

double Chi2(const std::vector<NetworkPair>& pairs, const std::vector<double>& residual) {
  double c = 0;
  for (size_t k = 0; k < pairs.size(); ++k) c += std::pow(residual[k] / pairs[k].sigma_m, 2);
  return c;
}

// The coordinates of board i its pairs can resolve: x, y always; z only when the pair directions have
// a vertical component (anchors all at one height resolve no vertical displacement).
std::array<bool, 3> ResolvableAxes(int i, const std::vector<NetworkBoard>& boards, const std::vector<NetworkPair>& pairs,
                                   bool horizontal_only) {
  double zz = 0, all = 0;
  for (const NetworkPair& p : pairs) {
    if (p.a != i && p.b != i) continue;
    const int j = p.a == i ? p.b : p.a;
    const Eigen::Vector3d u = (boards[size_t(i)].position_m - boards[size_t(j)].position_m).normalized();
    zz += u.z() * u.z();
    all += 1;
  }
  return {true, true, !horizontal_only && zz > 0.05 * all};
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
        all.push_back(SurveyBoard{id, std::nullopt, 16385, std::nullopt});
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
  // Observability per connected component of the pair graph: a component is determined when it holds
  // a board whose delay is given, or has at least 3 boards and an odd cycle (any triangle of boards
  // that all ranged with each other); without one, d can rise on one side as it falls on the other.
  std::vector<int> local(static_cast<size_t>(n), -1);
  std::vector<BoardId> active_ids;
  for (size_t k = 0; k < active.size(); ++k) {
    local[size_t(active[k])] = int(k);
    active_ids.push_back(all[size_t(active[k])].id);
  }
  if (active.empty()) {
    return Status(StatusCode::kDegenerate, "delays not observable: no surveyed board has an accepted range");
  }
  std::vector<std::pair<int, int>> edges;
  for (const NetworkPair& p : pairs) edges.push_back({local[size_t(p.a)], local[size_t(p.b)]});
  const std::vector<int> comp = Components(int(active.size()), edges);
  const int components = *std::max_element(comp.begin(), comp.end()) + 1;
  for (int c = 0; c < components; ++c) {
    std::vector<int> members;
    bool fixed = false;
    for (size_t k = 0; k < active.size(); ++k) {
      if (comp[k] != c) continue;
      members.push_back(int(k));
      fixed = fixed || all[size_t(active[k])].known_delay_error_ticks.has_value();
    }
    if (fixed) continue;
    std::vector<int> sub(active.size(), -1);
    for (size_t k = 0; k < members.size(); ++k) sub[size_t(members[k])] = int(k);
    std::vector<std::pair<int, int>> sub_edges;
    for (const auto& [x, y] : edges) {
      if (comp[size_t(x)] == c) sub_edges.push_back({sub[size_t(x)], sub[size_t(y)]});
    }
    std::vector<int> labels(active.size(), -1);
    for (int k : members) labels[size_t(k)] = 0;
    std::string names;
    for (size_t k = 0; k < members.size() && k < 8; ++k) {
      names += (k ? ", " : "") + BoardName(active_ids[size_t(members[k])]);
    }
    if (members.size() > 8) names += ", +" + std::to_string(members.size() - 8) + " more";
    const std::string where = components > 1 ? " (one of " + std::to_string(components) + " unconnected groups)" : "";
    if (members.size() < 3) {
      return Status(StatusCode::kDegenerate, "delays not observable: {" + names + "}" + where + " has " +
                                                 std::to_string(members.size()) +
                                                 " board(s) with accepted ranges, at least 3 needed (or a known delay)");
    }
    if (IsBipartite(int(members.size()), sub_edges)) {
      return Status(StatusCode::kDegenerate,
                    "delays not observable: {" + names + "}" + where +
                        ": the pair graph has no odd cycle (no triangle of boards that all ranged with each other), "
                        "so one delay can rise as its neighbours' fall");
    }
  }
  if (components > 1) {
    out.problems.push_back("the pair graph is disconnected: " + DescribeComponents(comp, active_ids) +
                           " never ranged with each other (each group is solved on its own)");
  }

  // Network: delays of the active boards free, positions at the survey.
  std::vector<NetworkBoard> net(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    net[size_t(i)].id = all[size_t(i)].id;
    if (all[size_t(i)].position_m) net[size_t(i)].position_m = *all[size_t(i)].position_m;
    net[size_t(i)].delay_free = pair_count[size_t(i)] > 0 && !all[size_t(i)].known_delay_error_ticks;
    net[size_t(i)].delay_ticks = all[size_t(i)].known_delay_error_ticks.value_or(0.0);
  }

  // Moved-anchor search on Huber solves: while some board has min_outlier_pairs outlying pairs, try
  // freeing the position of each such board; the one whose release explains most of the chi-square
  // (at least suspect_fraction of the excess over its dof) by a displacement of at least
  // min_displacement_m is the suspect. A single bad pair makes one outlier per board: not a suspect.
  NetworkOptions huber = options.network;
  if (huber.loss == RobustLoss::kHuberThenTukey) huber.loss = RobustLoss::kHuber;
  std::vector<bool> suspect(static_cast<size_t>(n), false);
  for (int round = 0; round < options.max_suspects; ++round) {
    Result<NetworkSolution> s = AdjustNetwork(net, pairs, huber);
    if (!s.ok()) return s.status();
    const double chi2 = Chi2(pairs, s->residual_m);
    const double excess = chi2 - std::max(0, s->dof);
    int best = -1;
    double best_chi2 = chi2;
    std::vector<NetworkBoard> best_net;
    for (int i : active) {
      if (suspect[size_t(i)] || OutlierPairs(i, pairs, s->residual_m, options.outlier_z) < options.min_outlier_pairs) continue;
      std::vector<NetworkBoard> trial = net;
      trial[size_t(i)].position_free = ResolvableAxes(i, net, pairs, options.displacement_horizontal_only);
      Result<NetworkSolution> t = AdjustNetwork(trial, pairs, huber);
      if (!t.ok()) continue;  // its position is not resolvable with its delay: cannot be tested
      const double c = Chi2(pairs, t->residual_m);
      const double moved = (t->boards[size_t(i)].position_m - *all[size_t(i)].position_m).norm();
      if (c < best_chi2 && moved >= options.min_displacement_m) {
        best = i;
        best_chi2 = c;
        best_net = trial;
        best_net[size_t(i)].position_m = t->boards[size_t(i)].position_m;
      }
    }
    if (best < 0 || chi2 - best_chi2 < options.suspect_fraction * excess) break;
    suspect[size_t(best)] = true;
    net = best_net;
  }

  Result<NetworkSolution> solved = AdjustNetwork(net, pairs, options.network);
  if (!solved.ok()) {
    // A freed suspect can leave the robust solve unobservable (its pairs rejected): solve with every
    // position at the survey; the suspects stay flagged.
    bool any = false;
    for (int i = 0; i < n; ++i) {
      any = any || suspect[size_t(i)];
      net[size_t(i)].position_free = {false, false, false};
      if (all[size_t(i)].position_m) net[size_t(i)].position_m = *all[size_t(i)].position_m;
    }
    if (!any) return solved.status();
    solved = AdjustNetwork(net, pairs, options.network);
    if (!solved.ok()) return solved.status();
    out.problems.push_back("suspect positions could not be re-estimated; their delays absorb part of the error");
  }
  const NetworkSolution& s = *solved;
  if (s.tukey_fell_back) {
    out.problems.push_back("rejecting the outlying pairs would leave a board without any: they are down-weighted "
                           "(Huber) instead; check the pairs with the largest residuals");
  }
  out.iterations = s.iterations;
  out.reduced_chi2 = s.dof > 0 ? s.chi2 / s.dof : 0;

  // Final values per board and per pair (from `s`, or from the isolation re-solve below).
  std::vector<double> delay(static_cast<size_t>(n), 0.0), sigma(static_cast<size_t>(n), 0.0);
  std::vector<bool> estimated(static_cast<size_t>(n), false);
  for (int i = 0; i < n; ++i) {
    if (s.delay_index[size_t(i)] < 0) continue;
    estimated[size_t(i)] = true;
    delay[size_t(i)] = s.boards[size_t(i)].delay_ticks;
    sigma[size_t(i)] = std::sqrt(s.covariance(s.delay_index[size_t(i)], s.delay_index[size_t(i)]));
  }
  std::vector<double> residual = s.residual_m, weight = s.weight;
  std::vector<Eigen::Vector3d> position;
  for (const NetworkBoard& b : s.boards) position.push_back(b.position_m);

  // Plausibility: a board whose delay error sits far from the others' (median) has absorbed something
  // a delay does not explain, typically a displacement along the direction of its neighbours (a corner
  // anchor of a small network, where the release test cannot separate the two).
  std::vector<double> sorted;
  for (int i = 0; i < n; ++i) {
    if (estimated[size_t(i)]) sorted.push_back(delay[size_t(i)]);
    if (all[size_t(i)].known_delay_error_ticks && pair_count[size_t(i)] > 0) sorted.push_back(*all[size_t(i)].known_delay_error_ticks);
  }
  std::sort(sorted.begin(), sorted.end());
  const size_t ne = sorted.size();
  const double median_d = ne % 2 ? sorted[ne / 2] : 0.5 * (sorted[ne / 2 - 1] + sorted[ne / 2]);
  // Rejected pairs gathering on one board: the board, not its links, is likely at fault.
  std::vector<int> rejected(static_cast<size_t>(n), 0), total(static_cast<size_t>(n), 0);
  for (size_t k = 0; k < pairs.size(); ++k) {
    for (int v : {pairs[k].a, pairs[k].b}) {
      ++total[size_t(v)];
      if (weight[k] <= 0) ++rejected[size_t(v)];
    }
  }
  int most = 0, second = 0;
  for (int r : rejected) {
    if (r > most) {
      second = most;
      most = r;
    } else if (r > second) {
      second = r;
    }
  }
  std::vector<std::string> isolated_note(static_cast<size_t>(n));
  bool any_isolated = false;
  for (int i = 0; i < n; ++i) {
    if (!estimated[size_t(i)] || suspect[size_t(i)]) continue;
    if (std::fabs(delay[size_t(i)] - median_d) > options.max_delay_deviation_ticks) {
      isolated_note[size_t(i)] = "delay error " + Ticks(delay[size_t(i)]) + " ticks is " + Ticks(delay[size_t(i)] - median_d) +
                                 " from the boards' median, beyond the plausible " +
                                 Ticks(options.max_delay_deviation_ticks) + ": moved, wrong survey, or a faulty board";
    } else if (rejected[size_t(i)] >= options.suspect_rejected_pairs && rejected[size_t(i)] == most && most > second) {
      isolated_note[size_t(i)] = std::to_string(rejected[size_t(i)]) + " of its " + std::to_string(total[size_t(i)]) +
                                 " pairs rejected, more than any other board's: moved, wrong survey, or obstructed";
    }
    any_isolated = any_isolated || !isolated_note[size_t(i)].empty();
  }

  // Isolation: solve the other boards' delays without the suspects' pairs, so the suspects' errors do
  // not leak into them. Kept only when the rest stays observable; the suspects keep the first solve's
  // values (flagged).
  if (any_isolated) {
    std::vector<NetworkPair> rest;
    std::vector<size_t> rest_index;
    std::vector<int> count(static_cast<size_t>(n), 0);
    for (size_t k = 0; k < pairs.size(); ++k) {
      if (!isolated_note[size_t(pairs[k].a)].empty() || !isolated_note[size_t(pairs[k].b)].empty()) continue;
      rest.push_back(pairs[k]);
      rest_index.push_back(k);
      ++count[size_t(pairs[k].a)];
      ++count[size_t(pairs[k].b)];
    }
    std::vector<int> lidx(static_cast<size_t>(n), -1);
    int m = 0;
    for (int i = 0; i < n; ++i) {
      if (count[size_t(i)] > 0) lidx[size_t(i)] = m++;
    }
    std::vector<std::pair<int, int>> e;
    for (const NetworkPair& p : rest) e.push_back({lidx[size_t(p.a)], lidx[size_t(p.b)]});
    bool observable = m >= 3 && !IsBipartite(m, e);
    if (observable) {
      const std::vector<int> c = Components(m, e);
      observable = *std::max_element(c.begin(), c.end()) == 0;
    }
    std::vector<NetworkBoard> net2 = net;
    for (int i = 0; i < n; ++i) {
      if (count[size_t(i)] > 0) continue;
      net2[size_t(i)].delay_free = false;
      net2[size_t(i)].position_free = {false, false, false};
    }
    Result<NetworkSolution> s2 = observable ? AdjustNetwork(net2, rest, options.network) : Result<NetworkSolution>(Status(StatusCode::kDegenerate, "rest not observable"));
    if (s2.ok()) {
      for (int i = 0; i < n; ++i) {
        if (s2->delay_index[size_t(i)] < 0) continue;
        delay[size_t(i)] = s2->boards[size_t(i)].delay_ticks;
        sigma[size_t(i)] = std::sqrt(s2->covariance(s2->delay_index[size_t(i)], s2->delay_index[size_t(i)]));
        position[size_t(i)] = s2->boards[size_t(i)].position_m;
      }
      for (size_t r = 0; r < rest.size(); ++r) {
        residual[rest_index[r]] = s2->residual_m[r];
        weight[rest_index[r]] = s2->weight[r];
      }
      std::string names;
      for (int i = 0; i < n; ++i) {
        if (isolated_note[size_t(i)].empty()) continue;
        names += (names.empty() ? "" : ", ") + BoardName(all[size_t(i)].id);
      }
      out.problems.push_back("the other boards' delays were solved without the pairs of " + names);
    } else {
      out.problems.push_back("the suspect boards cannot be left out (the rest is not observable): the other delays "
                             "may absorb part of their error");
    }
  }

  std::vector<double> sum_sq(static_cast<size_t>(n), 0.0);
  std::vector<int> accepted(static_cast<size_t>(n), 0);
  for (size_t k = 0; k < pairs.size(); ++k) {
    const NetworkPair& p = pairs[k];
    PairResidual r;
    r.a = all[size_t(p.a)].id;
    r.b = all[size_t(p.b)].id;
    r.measured_m = p.range_m;
    r.residual_m = residual[k];
    r.expected_m = p.range_m - residual[k];
    r.sigma_m = p.sigma_m;
    r.weight = weight[k];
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
    if (all[size_t(i)].known_delay_error_ticks) {
      b.flags |= kFlagFixed;
      b.delay_error_ticks = *all[size_t(i)].known_delay_error_ticks;
      b.residual_rms_m = accepted[size_t(i)] > 0 ? std::sqrt(sum_sq[size_t(i)] / accepted[size_t(i)]) : 0;
      if (b.rejected_pairs > 0) complete = false;
      continue;
    }
    if (!estimated[size_t(i)]) {
      complete = false;
      continue;
    }
    b.estimated = true;
    b.delay_error_ticks = delay[size_t(i)];
    b.sigma_ticks = sigma[size_t(i)];
    b.proposed_register_ticks = Proposed(b.current_register_ticks, b.delay_error_ticks);
    b.residual_rms_m = accepted[size_t(i)] > 0 ? std::sqrt(sum_sq[size_t(i)] / accepted[size_t(i)]) : 0;
    if (b.sigma_ticks > options.low_confidence_sigma_ticks) {
      b.flags |= kFlagLowConfidence;
      out.problems.push_back(BoardName(b.id) + ": delay sigma " + Ticks(b.sigma_ticks) + " ticks is above " +
                             Ticks(options.low_confidence_sigma_ticks));
    }
    if (b.rejected_pairs > 0) complete = false;
    if (!isolated_note[size_t(i)].empty()) {
      complete = false;
      b.flags |= kFlagSuspectPosition;
      b.note = isolated_note[size_t(i)];
      out.problems.push_back(BoardName(b.id) + ": " + b.note);
    }
    if (suspect[size_t(i)]) {
      complete = false;
      b.flags |= kFlagSuspectPosition;
      b.suspected_displacement_m = position[size_t(i)] - *all[size_t(i)].position_m;
      if (b.suspected_displacement_m->norm() == 0) b.suspected_displacement_m.reset();
      char buf[160];
      const Eigen::Vector3d dm = b.suspected_displacement_m.value_or(Eigen::Vector3d::Zero());
      std::snprintf(buf, sizeof buf,
                    "residuals show a position error of %.3f m (%+.3f, %+.3f, %+.3f): moved, or wrong survey",
                    dm.norm(), dm[0], dm[1], dm[2]);
      b.note = buf;
      out.problems.push_back(BoardName(b.id) + ": " + buf);
    }
  }
  out.complete = complete;
  return out;
}

}  // namespace uwb::calibration
