#include "daemon/calibration/range_network.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/time/device_time.h"

namespace uwb::calibration {
namespace {

constexpr double kK = kMetresPerDeviceTick;
const char* const kAxis[3] = {"x", "y", "z"};

struct Layout {
  std::vector<int> delay_index;
  std::vector<std::array<int, 3>> position_index;
  int count = 0;
};

Layout MakeLayout(const std::vector<NetworkBoard>& boards) {
  Layout l;
  for (const NetworkBoard& b : boards) {
    l.delay_index.push_back(b.delay_free ? l.count++ : -1);
    std::array<int, 3> p{-1, -1, -1};
    for (int c = 0; c < 3; ++c) p[size_t(c)] = b.position_free[size_t(c)] ? l.count++ : -1;
    l.position_index.push_back(p);
  }
  return l;
}

std::string ParamName(const std::vector<NetworkBoard>& boards, const Layout& l, int param) {
  for (size_t i = 0; i < boards.size(); ++i) {
    if (l.delay_index[i] == param) return BoardName(boards[i].id) + " delay";
    for (int c = 0; c < 3; ++c) {
      if (l.position_index[i][size_t(c)] == param) return BoardName(boards[i].id) + " " + kAxis[c];
    }
  }
  return "parameter " + std::to_string(param);
}

double Model(const std::vector<NetworkBoard>& b, const NetworkPair& p) {
  return (b[size_t(p.a)].position_m - b[size_t(p.b)].position_m).norm() +
         0.5 * kK * (b[size_t(p.a)].delay_ticks + b[size_t(p.b)].delay_ticks);
}

double Weight(RobustLoss loss, bool tukey_phase, double z, const NetworkOptions& o) {
  const double az = std::fabs(z);
  if (loss == RobustLoss::kNone) return 1.0;
  if (tukey_phase) {
    if (az >= o.tukey_c) return 0.0;
    const double t = 1.0 - (z / o.tukey_c) * (z / o.tukey_c);
    return t * t;
  }
  return az <= o.huber_k ? 1.0 : o.huber_k / az;
}

double Rho(RobustLoss loss, bool tukey_phase, double z, const NetworkOptions& o) {
  const double az = std::fabs(z);
  if (loss == RobustLoss::kNone) return 0.5 * z * z;
  if (tukey_phase) {
    const double c2 = o.tukey_c * o.tukey_c / 6.0;
    if (az >= o.tukey_c) return c2;
    const double t = 1.0 - (z / o.tukey_c) * (z / o.tukey_c);
    return c2 * (1.0 - t * t * t);
  }
  return az <= o.huber_k ? 0.5 * z * z : o.huber_k * az - 0.5 * o.huber_k * o.huber_k;
}

double Cost(const std::vector<NetworkBoard>& b, const std::vector<NetworkPair>& pairs, RobustLoss loss,
            bool tukey, const NetworkOptions& o) {
  double c = 0;
  for (const NetworkPair& p : pairs) c += Rho(loss, tukey, (p.range_m - Model(b, p)) / p.sigma_m, o);
  return c;
}

// Normal equations with the weights given (one per pair); J rows in units of 1/sigma.
void Normal(const std::vector<NetworkBoard>& b, const std::vector<NetworkPair>& pairs, const Layout& l,
            const std::vector<double>& w, Eigen::MatrixXd* n, Eigen::VectorXd* g) {
  n->setZero(l.count, l.count);
  g->setZero(l.count);
  Eigen::VectorXd row(l.count);
  for (size_t k = 0; k < pairs.size(); ++k) {
    const NetworkPair& p = pairs[k];
    if (w[k] <= 0) continue;
    row.setZero();
    const Eigen::Vector3d diff = b[size_t(p.a)].position_m - b[size_t(p.b)].position_m;
    const double dist = diff.norm();
    const Eigen::Vector3d u = dist > 1e-9 ? Eigen::Vector3d(diff / dist) : Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      const int ia = l.position_index[size_t(p.a)][size_t(c)];
      const int ib = l.position_index[size_t(p.b)][size_t(c)];
      if (ia >= 0) row[ia] += u[c];
      if (ib >= 0) row[ib] -= u[c];
    }
    if (l.delay_index[size_t(p.a)] >= 0) row[l.delay_index[size_t(p.a)]] += 0.5 * kK;
    if (l.delay_index[size_t(p.b)] >= 0) row[l.delay_index[size_t(p.b)]] += 0.5 * kK;
    const double r = p.range_m - Model(b, p);
    const double wk = w[k] / (p.sigma_m * p.sigma_m);
    n->noalias() += wk * row * row.transpose();
    *g += wk * r * row;
  }
}

void Apply(std::vector<NetworkBoard>* b, const Layout& l, const Eigen::VectorXd& step, double scale) {
  for (size_t i = 0; i < b->size(); ++i) {
    if (l.delay_index[i] >= 0) (*b)[i].delay_ticks += scale * step[l.delay_index[i]];
    for (int c = 0; c < 3; ++c) {
      const int k = l.position_index[i][size_t(c)];
      if (k >= 0) (*b)[i].position_m[c] += scale * step[k];
    }
  }
}

double StepSizeM(const Layout& l, const Eigen::VectorXd& step, const std::vector<NetworkBoard>& b) {
  double m = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    if (l.delay_index[i] >= 0) m = std::max(m, std::fabs(step[l.delay_index[i]]) * kK);
    for (int c = 0; c < 3; ++c) {
      const int k = l.position_index[i][size_t(c)];
      if (k >= 0) m = std::max(m, std::fabs(step[k]));
    }
  }
  return m;
}

// Checks that the (equilibrated) normal matrix is well conditioned; names the weak direction if not.
Status CheckRank(const Eigen::MatrixXd& n, const std::vector<NetworkBoard>& boards, const Layout& l,
                 double tolerance) {
  for (int i = 0; i < l.count; ++i) {
    if (!(n(i, i) > 0)) {
      return Status(StatusCode::kDegenerate,
                    "not observable: no accepted pair constrains " + ParamName(boards, l, i));
    }
  }
  const Eigen::VectorXd d = n.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd e = d.asDiagonal() * n * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(e);
  if (es.info() != Eigen::Success) return Status(StatusCode::kInternal, "eigen decomposition failed");
  const double lo = es.eigenvalues()[0];
  if (lo > tolerance) return Status::Ok();
  const Eigen::VectorXd v = es.eigenvectors().col(0);
  std::vector<std::pair<double, int>> parts;
  for (int i = 0; i < l.count; ++i) parts.push_back({-std::fabs(v[i]), i});
  std::sort(parts.begin(), parts.end());
  std::string names;
  for (size_t k = 0; k < parts.size() && k < 6; ++k) {
    if (-parts[k].first < 0.05) break;
    if (!names.empty()) names += ", ";
    names += ParamName(boards, l, parts[k].second);
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, " (smallest scaled eigenvalue %.2e)", lo);
  return Status(StatusCode::kDegenerate,
                "not observable: the ranges leave a direction free that moves " + names + buf);
}

}  // namespace

Result<NetworkSolution> AdjustNetwork(const std::vector<NetworkBoard>& boards,
                                      const std::vector<NetworkPair>& pairs, const NetworkOptions& options) {
  for (const NetworkPair& p : pairs) {
    if (p.a < 0 || p.b < 0 || size_t(p.a) >= boards.size() || size_t(p.b) >= boards.size() || p.a == p.b) {
      return Status(StatusCode::kInvalidArgument, "pair refers to a board index out of range");
    }
    if (!(p.sigma_m > 0) || !std::isfinite(p.range_m)) {
      return Status(StatusCode::kInvalidArgument,
                    "pair " + BoardName(boards[size_t(p.a)].id) + " - " + BoardName(boards[size_t(p.b)].id) +
                        ": sigma must be > 0 and the range finite");
    }
  }
  const Layout l = MakeLayout(boards);
  NetworkSolution s;
  s.boards = boards;
  s.delay_index = l.delay_index;
  s.position_index = l.position_index;
  s.residual_m.assign(pairs.size(), 0.0);
  s.weight.assign(pairs.size(), 1.0);
  if (l.count == 0) return Status(StatusCode::kInvalidArgument, "nothing to solve: no free parameter");

  Eigen::MatrixXd n;
  Eigen::VectorXd g;
  std::vector<double> w(pairs.size(), 1.0);
  // The rank test runs on the unweighted structure first, so a degenerate problem is named before any
  // iteration can wander.
  Normal(s.boards, pairs, l, w, &n, &g);
  if (Status st = CheckRank(n, s.boards, l, options.rank_tolerance); !st.ok()) return st;

  bool tukey = false;
  std::vector<NetworkBoard> huber_boards;
  const bool two_phase = options.loss == RobustLoss::kHuberThenTukey;
  const RobustLoss phase_loss = options.loss == RobustLoss::kNone ? RobustLoss::kNone : RobustLoss::kHuber;
  RobustLoss loss = phase_loss;
  for (int it = 0; it < options.max_iterations; ++it) {
    s.iterations = it + 1;
    for (size_t k = 0; k < pairs.size(); ++k) {
      w[k] = Weight(loss, tukey, (pairs[k].range_m - Model(s.boards, pairs[k])) / pairs[k].sigma_m, options);
    }
    Normal(s.boards, pairs, l, w, &n, &g);
    Eigen::LDLT<Eigen::MatrixXd> ldlt(n);
    const bool singular = ldlt.info() != Eigen::Success || !ldlt.isPositive() ||
                          !CheckRank(n, s.boards, l, options.rank_tolerance).ok();
    if (singular && tukey) {
      // Tukey rejected every pair some parameter had: keep the Huber optimum instead.
      s.boards = huber_boards;
      tukey = false;
      s.tukey_fell_back = true;
      s.converged = true;
      break;
    }
    if (singular) {
      if (Status st = CheckRank(n, s.boards, l, options.rank_tolerance); !st.ok()) return st;
      return Status(StatusCode::kDegenerate, "normal equations singular after re-weighting");
    }
    const Eigen::VectorXd step = ldlt.solve(g);
    const double before = Cost(s.boards, pairs, loss, tukey, options);
    double scale = 1.0;
    std::vector<NetworkBoard> trial = s.boards;
    for (int h = 0; h < 20; ++h) {
      trial = s.boards;
      Apply(&trial, l, step, scale);
      if (Cost(trial, pairs, loss, tukey, options) <= before * (1 + 1e-12) + 1e-15) break;
      scale *= 0.5;
    }
    s.boards = trial;
    const double moved = StepSizeM(l, step, s.boards) * scale;
    if (moved < options.step_tolerance_m) {
      if (two_phase && !tukey) {
        tukey = true;  // switch to Tukey from the Huber optimum
        huber_boards = s.boards;
        continue;
      }
      s.converged = true;
      break;
    }
  }

  // Final weights, residuals and covariance at the solution (falling back to the Huber optimum if the
  // Tukey weights leave a parameter without information).
  int effective = 0;
  for (int attempt = 0; attempt < 2; ++attempt) {
    effective = 0;
    s.chi2 = 0;
    for (size_t k = 0; k < pairs.size(); ++k) {
      s.residual_m[k] = pairs[k].range_m - Model(s.boards, pairs[k]);
      const double z = s.residual_m[k] / pairs[k].sigma_m;
      w[k] = Weight(loss, tukey, z, options);
      s.weight[k] = w[k];
      if (w[k] > 0) ++effective;
      s.chi2 += w[k] * z * z;
    }
    Normal(s.boards, pairs, l, w, &n, &g);
    Status st = CheckRank(n, s.boards, l, options.rank_tolerance);
    if (st.ok()) break;
    if (!tukey || attempt == 1) return st;
    s.boards = huber_boards;
    tukey = false;
    s.tukey_fell_back = true;
  }
  s.dof = effective - l.count;
  s.scale = s.dof > 0 ? std::max(1.0, s.chi2 / s.dof) : 1.0;
  s.covariance = n.ldlt().solve(Eigen::MatrixXd::Identity(l.count, l.count)) * s.scale;
  return s;
}

}  // namespace uwb::calibration
