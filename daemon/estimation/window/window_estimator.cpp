#include "daemon/estimation/window/window_estimator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "core/estimation/motion_model.h"
#include "core/estimation/nlos.h"
#include "core/estimation/range_model.h"
#include "daemon/estimation/window/block_tridiagonal.h"

namespace uwb {
namespace {

constexpr double kNs = 1e-9;
constexpr double kNewNodeFraction = 0.9;  // a range this far (x node_spacing_s) past the head opens a node
// A full solve stops after a Gauss-Newton step shorter than this (metres): the next solve starts
// from its result, so the remainder is not lost, only deferred.
constexpr double kStepTolerance_m = 5e-3;
// Per-anchor biases learn only from nodes whose mean squared normalised residual is below this,
// and one range counts for at most kBiasLearnMaxStepS seconds (as the tag's EKF).
constexpr double kBiasLearnMaxNis = 1.5;
constexpr double kBiasLearnMaxStepS = 0.1;
// Sigma of an under-determined node's tie to its predicted position along unobserved directions, m.
constexpr double kTieSigma_m = 0.05;

// Skewed robust loss of z = residual / sigma: quadratic (weight 1) for |z| <= k, beyond it
// Cauchy-like, rho = k^2/2 + c^2/2 log(1 + (z^2 - k^2)/c^2), IRLS weight 1 / (1 + (z^2 - k^2)/c^2)
// (continuous at k, redescending). k and c per sign: long residuals (NLOS-like) leave the
// quadratic part sooner and fall faster than short ones. Inliers keep weight 1, so the solution
// of consistent ranges is the least-squares one (no skew-induced shift).
struct Robust {
  double weight = 1;
  double rho = 0;
};
Robust SkewedLoss(double z, const WindowSettings& w) {
  const bool is_long = z >= 0;
  const double k = is_long ? w.long_quadratic : w.short_quadratic;
  const double z2 = z * z;
  if (z2 <= k * k) return {1.0, 0.5 * z2};
  const double c = is_long ? w.long_scale : w.short_scale;
  const double u = (z2 - k * k) / (c * c);
  return {1.0 / (1.0 + u), 0.5 * k * k + 0.5 * c * c * std::log1p(u)};
}

template <int D>
struct Scratch {
  using E = WindowEstimator<D>;
  std::array<typename E::Block, kMaxWindowNodes> diag;
  std::array<typename E::Block, kMaxWindowNodes> lower;
  std::array<typename E::State, kMaxWindowNodes> rhs;
  std::array<typename E::State, kMaxWindowNodes> trial;
  std::array<int, kMaxWindowNodes> first;
  BlockTridiagonalCholesky<E::S, kMaxWindowNodes> chol;
};

template <int D>
Scratch<D>& GetScratch() {
  static thread_local Scratch<D> s;  // one per thread: shared by every estimator on it
  return s;
}

int64_t ToNs(double s) { return static_cast<int64_t>(s * 1e9); }

}  // namespace

template <int D>
WindowEstimator<D>::WindowEstimator(const AnchorTable* anchors, const FilterSettings& settings,
                                    const WindowSettings& window)
    : anchors_(anchors) {
  if (const Status st = settings.Validate(); !st.ok()) {
    status_ = st;
  } else if (const Status wt = window.Validate(); !wt.ok()) {
    status_ = wt;
  }
  settings_ = status_.ok() ? settings : FilterSettings{};
  window_ = status_.ok() ? window : WindowSettings{};
  sigma_m_ = settings_.range_sigma_m;
}

template <int D>
Status WindowEstimator<D>::Configure(const FilterSettings& settings, const WindowSettings& window) {
  if (const Status st = settings.Validate(); !st.ok()) return st;
  if (const Status st = window.Validate(); !st.ok()) return st;
  const bool reset = settings.mode != settings_.mode || settings.fixed_height_m != settings_.fixed_height_m ||
                     window.node_spacing_s != window_.node_spacing_s;
  settings_ = settings;
  window_ = window;
  status_ = Status();
  if (reset) Reset();
  return Status();
}

template <int D>
Status WindowEstimator<D>::SetBounds(const SiteBounds& bounds) {
  if (const Status st = bounds.Validate(); !st.ok()) return st;
  bounds_ = bounds;
  have_bounds_ = !bounds.empty();
  bounds_cap_m2_ = 1e30;
  if (bounds_.has_floor()) {
    Vector2 lo = bounds_.vertices[0], hi = bounds_.vertices[0];
    for (size_t i = 1; i < bounds_.vertex_count; ++i) {
      lo = lo.cwiseMin(bounds_.vertices[i]);
      hi = hi.cwiseMax(bounds_.vertices[i]);
    }
    bounds_cap_m2_ = double((hi - lo).squaredNorm()) / 4;
  }
  return Status();
}

template <int D>
void WindowEstimator<D>::Reset() {
  DropFix();
  buffer_.Clear();
  counters_ = TrackerCounters{};
  window_counters_ = WindowCounters{};
  have_range_time_ = false;
  sigma_m_ = settings_.range_sigma_m;
  bias_m_.fill(0);
  bias_t_100us_.fill(0);
  bias_seen_.reset();
}

template <int D>
void WindowEstimator<D>::DropFix() {
  if (sink_ != nullptr) FlushSmoothed();
  has_fix_ = false;
  have_height_ = false;
  doubt_active_ = false;
  node_count_ = 0;
  range_count_ = 0;
  pending_full_ = false;
}

template <int D>
Eigen::Vector3d WindowEstimator<D>::Position3(const State& x, double dt_s) const {
  Eigen::Vector3d p;
  const Pos q = x.template head<D>() + x.template tail<D>() * dt_s;
  if constexpr (D == 2) {
    p << q, settings_.fixed_height_m;
  } else {
    p = q;
  }
  return p;
}

template <int D>
typename WindowEstimator<D>::Block WindowEstimator<D>::ProcessNoise(double dt_s) const {
  const double a = std::max<double>(settings_.accel_noise_mps2, 1e-3);
  const double dt = std::abs(dt_s);
  const AxisTransition t = ConstantVelocityTransition(dt, a);
  Block q = Block::Zero();
  q.template topLeftCorner<D, D>().diagonal().setConstant(t.q_pp);
  q.template topRightCorner<D, D>().diagonal().setConstant(t.q_pv);
  q.template bottomLeftCorner<D, D>().diagonal().setConstant(t.q_pv);
  q.template bottomRightCorner<D, D>().diagonal().setConstant(t.q_vv);
  return q;
}

template <int D>
typename WindowEstimator<D>::Motion WindowEstimator<D>::MotionBetween(double dt_s, bool damp) const {
  const double a = std::max<double>(settings_.accel_noise_mps2, 1e-3);
  const double dt = std::max(dt_s, 1e-4);
  const bool coast = (damp || dt > settings_.coast_flag_s) && settings_.coast_velocity_decay_s > 0;
  const AxisTransition t = coast ? DecayingVelocityTransition(dt, a, settings_.coast_velocity_decay_s)
                                 : ConstantVelocityTransition(dt, a);
  Motion m;
  m.f.template topRightCorner<D, D>().diagonal().setConstant(t.f_pv);
  m.f.template bottomRightCorner<D, D>().diagonal().setConstant(t.f_vv);
  const double det = t.q_pp * t.q_vv - t.q_pv * t.q_pv;
  m.qi.template topLeftCorner<D, D>().diagonal().setConstant(t.q_vv / det);
  m.qi.template topRightCorner<D, D>().diagonal().setConstant(-t.q_pv / det);
  m.qi.template bottomLeftCorner<D, D>().diagonal().setConstant(-t.q_pv / det);
  m.qi.template bottomRightCorner<D, D>().diagonal().setConstant(t.q_pp / det);
  return m;
}

template <int D>
double WindowEstimator<D>::RangeFactor(const StoredRange& r, const State& x, Block* h, State* b) const {
  const Eigen::Vector3d p = Position3(x, r.dt_s);
  const Eigen::Vector3d d = p - anchors_->at(r.anchor).position;
  const double pred = d.norm();
  if (pred < kMinJacobianRange_m) return 0;
  const double sigma = sigma_m_ * double(r.sigma_scale);
  const double e = double(r.range_m) - pred;
  const Robust rob = SkewedLoss(e / sigma, window_);
  if (h != nullptr) {
    const Pos u = d.template head<D>() / pred;
    const double w = rob.weight / (sigma * sigma);
    const Eigen::Matrix<double, D, D> uu = w * u * u.transpose();
    h->template topLeftCorner<D, D>() += uu;
    b->template head<D>() += (w * e) * u;
    if (r.dt_s != 0) {  // J = [u, dt u]: the velocity blocks only for a range after its node's time
      const double dt = double(r.dt_s);
      h->template topRightCorner<D, D>() += dt * uu;
      h->template bottomLeftCorner<D, D>() += dt * uu;
      h->template bottomRightCorner<D, D>() += (dt * dt) * uu;
      b->template tail<D>() += (w * e * dt) * u;
    }
  }
  return rob.rho;
}

template <int D>
double WindowEstimator<D>::NodeFactors(int k, int first_range, const State& x, Block* h, State* b) const {
  double cost = 0;
  const Node& node = nodes_[size_t(k)];
  if (k == 0) {
    const State dx = x - prior_mean_;
    cost += 0.5 * dx.dot(prior_info_ * dx);
    if (h != nullptr) {
      *h += prior_info_;
      b->noalias() -= prior_info_ * dx;
    }
  }
  for (int i = 0; i < node.ranges; ++i) cost += RangeFactor(ranges_[size_t(first_range + i)], x, h, b);
  if (node.hold == 1 || node.hold == 3) cost += TieFactor(node, first_range, x, h, b);
  if (node.hold == 2 || (node.hold == 3 && window_.damp_velocity_sigma_mps > 0)) {
    const double sv = node.hold == 2 ? window_.still_velocity_sigma_mps : window_.damp_velocity_sigma_mps;
    const double iv = 1.0 / (sv * sv);
    const Pos v = x.template tail<D>();
    cost += 0.5 * iv * v.squaredNorm();
    if (h != nullptr) {
      h->template bottomRightCorner<D, D>().diagonal().array() += iv;
      b->template tail<D>() -= iv * v;
    }
  }
  if constexpr (D == 3) {
    // Height hold while under-determined: z near the height the track had while observed (the
    // unobserved direction of a ceiling layout is mostly vertical; without it z, and with it x y
    // along the range circle, wander).
    if (node.hold != 0 && have_height_) {
      const double iz = 1.0 / (double(settings_.range_sigma_m) * double(settings_.range_sigma_m));
      const double r = x(2) - held_height_m_;
      cost += 0.5 * iz * r * r;
      if (h != nullptr) {
        (*h)(2, 2) += iz;
        (*b)(2) -= iz * r;
      }
    }
  }
  if (have_bounds_) {
    const double ib = 1.0 / (window_.bounds_sigma_m * window_.bounds_sigma_m);
    if (bounds_.has_floor()) {
      const Vector2 xy(x(0), x(1));
      const double dist = bounds_.FloorDistance(xy);
      if (dist > 0) {
        constexpr double eps = 1e-4;
        Eigen::Vector2d g((bounds_.FloorDistance(xy + Vector2(eps, 0)) - bounds_.FloorDistance(xy - Vector2(eps, 0))) / (2 * eps),
                          (bounds_.FloorDistance(xy + Vector2(0, eps)) - bounds_.FloorDistance(xy - Vector2(0, eps))) / (2 * eps));
        cost += 0.5 * ib * dist * dist;
        if (h != nullptr) {
          h->template topLeftCorner<2, 2>().noalias() += ib * g * g.transpose();
          b->template head<2>() -= (ib * dist) * g;
        }
      }
    }
    if constexpr (D == 3) {
      if (bounds_.has_height) {
        const double z = x(2);
        const double r = z > bounds_.z_max_m ? z - bounds_.z_max_m : (z < bounds_.z_min_m ? z - bounds_.z_min_m : 0.0);
        if (r != 0) {
          cost += 0.5 * ib * r * r;
          if (h != nullptr) {
            (*h)(2, 2) += ib;
            (*b)(2) -= ib * r;
          }
        }
      }
    }
  }
  return cost;
}

template <int D>
double WindowEstimator<D>::TieFactor(const Node& node, int first_range, const State& x, Block* h, State* b) const {
  using Mat = Eigen::Matrix<double, D, D>;
  Mat gram = Mat::Zero();
  const Eigen::Vector3d p = Position3(x, 0);
  for (int i = 0; i < node.ranges; ++i) {
    const Pos g = (p - anchors_->at(ranges_[size_t(first_range + i)].anchor).position).template head<D>();
    const double norm = g.norm();
    if (norm > 1e-3) gram.noalias() += (g / norm) * (g / norm).transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Mat> eig(gram);
  const double top = eig.eigenvalues()(D - 1);
  const double it = 1.0 / (kTieSigma_m * kTieSigma_m);
  Pos tie;
  for (int d = 0; d < D; ++d) tie(d) = double(node.tie[size_t(d)]);
  const Pos dp = x.template head<D>() - tie;
  double cost = 0;
  for (int k = 0; k < D; ++k) {
    if (top > 0 && eig.eigenvalues()(k) > 0.05 * top) continue;  // observed
    const Pos u = eig.eigenvectors().col(k);
    const double r = u.dot(dp);
    cost += 0.5 * it * r * r;
    if (h != nullptr) {
      h->template topLeftCorner<D, D>().noalias() += it * u * u.transpose();
      b->template head<D>() -= (it * r) * u;
    }
  }
  return cost;
}

template <int D>
double WindowEstimator<D>::MotionFactor(int k, const State& xk, const State& xk1, Block* hkk, Block* hk1k1,
                                        Block* lower, State* bk, State* bk1) const {
  const double dt = double(nodes_[size_t(k + 1)].t_ns - nodes_[size_t(k)].t_ns) * kNs;
  const uint8_t hold = nodes_[size_t(k + 1)].hold;
  const Motion m = MotionBetween(dt, hold == 1 || hold == 3);
  const State r = xk1 - m.f * xk;
  const State qr = m.qi * r;
  if (hkk != nullptr) {
    const Block qf = m.qi * m.f;
    hkk->noalias() += m.f.transpose() * qf;
    *hk1k1 += m.qi;
    *lower -= qf;
    bk->noalias() += m.f.transpose() * qr;
    *bk1 -= qr;
  }
  return 0.5 * r.dot(qr);
}

template <int D>
void WindowEstimator<D>::FullSolve() {
  Scratch<D>& s = GetScratch<D>();
  const int n = node_count_;
  int first = 0;
  for (int k = 0; k < n; ++k) {
    s.first[size_t(k)] = first;
    first += nodes_[size_t(k)].ranges;
  }
  const auto linearise = [&](const auto& xs, bool build) {
    double cost = 0;
    for (int k = 0; k < n; ++k) {
      if (build) {
        s.diag[size_t(k)].setZero();
        s.rhs[size_t(k)].setZero();
        if (k + 1 < n) s.lower[size_t(k)].setZero();
      }
    }
    for (int k = 0; k < n; ++k) {
      cost += NodeFactors(k, s.first[size_t(k)], xs(k), build ? &s.diag[size_t(k)] : nullptr,
                          build ? &s.rhs[size_t(k)] : nullptr);
      if (k + 1 < n) {
        cost += build ? MotionFactor(k, xs(k), xs(k + 1), &s.diag[size_t(k)], &s.diag[size_t(k + 1)],
                                     &s.lower[size_t(k)], &s.rhs[size_t(k)], &s.rhs[size_t(k + 1)])
                      : MotionFactor(k, xs(k), xs(k + 1), nullptr, nullptr, nullptr, nullptr, nullptr);
      }
    }
    return cost;
  };
  const auto current = [&](int k) -> const State& { return nodes_[size_t(k)].x; };
  const auto trial = [&](int k) -> const State& { return s.trial[size_t(k)]; };

  bool factored = false;
  bool have_info = false;  // s.chol holds the factor at (within 1 mm of) the solution
  for (int it = 0; it < window_.max_iterations; ++it) {
    const double cost = linearise(current, true);
    factored = s.chol.Factor(s.diag.data(), s.lower.data(), n);
    if (!factored) {
      for (int k = 0; k < n; ++k) s.diag[size_t(k)].diagonal().array() += 1e-6 + 1e-3 * s.diag[size_t(k)].diagonal().array();
      factored = s.chol.Factor(s.diag.data(), s.lower.data(), n);
      if (!factored) break;
    }
    ++window_counters_.iterations;
    std::array<State, kMaxWindowNodes>& step = s.rhs;  // solved in place
    s.chol.Solve(step.data());
    double max_step = 0;
    for (int k = 0; k < n; ++k) max_step = std::max(max_step, step[size_t(k)].template head<D>().cwiseAbs().maxCoeff());
    double scale = 1;
    bool accepted = max_step < 0.01;  // a short Gauss-Newton step near the optimum: no line search
    for (int half = 0; half < 5 && !accepted; ++half, scale *= 0.5) {
      for (int k = 0; k < n; ++k) s.trial[size_t(k)] = nodes_[size_t(k)].x + scale * step[size_t(k)];
      if (linearise(trial, false) <= cost + 1e-12) {
        accepted = true;
        break;
      }
    }
    if (!accepted) {
      have_info = true;  // the factor is at the current nodes
      break;
    }
    for (int k = 0; k < n; ++k) nodes_[size_t(k)].x += scale * step[size_t(k)];
    if (max_step * scale < kStepTolerance_m) {
      have_info = true;
      break;
    }
  }
  // The information of the head at the solution (weights of the solution).
  Block head_info = Block::Identity() * 1e-6;
  if (have_info && factored) {
    head_info = s.chol.LastInformation();
  } else {
    linearise(current, true);
    if (s.chol.Factor(s.diag.data(), s.lower.data(), n)) head_info = s.chol.LastInformation();
  }
  ++window_counters_.full_solves;
  pending_full_ = false;
  if (nodes_[size_t(n - 1)].hold == 0) {
    held_height_m_ = nodes_[size_t(n - 1)].x(D - 1);
    have_height_ = D == 3;
  }
  SetHead(head_info);
}

template <int D>
void WindowEstimator<D>::HeadUpdate(int first_range) {
  Node& head = nodes_[size_t(node_count_ - 1)];
  const State x0 = head.x;
  const Block info0 = head_info_;
  State x = x0;
  Block h = info0;
  for (int it = 0; it < 3; ++it) {
    h = info0;
    State b = -info0 * (x - x0);
    for (int i = first_range; i < range_count_; ++i) RangeFactor(ranges_[size_t(i)], x, &h, &b);
    const State dx = h.ldlt().solve(b);
    if (!dx.allFinite()) break;
    x += dx;
    if (dx.template head<D>().cwiseAbs().maxCoeff() < 1e-5) break;
  }
  if (x.allFinite()) head.x = x;
  ++window_counters_.head_updates;
  SetHead(h);
}

template <int D>
void WindowEstimator<D>::SetHead(const Block& head_information) {
  head_info_ = 0.5 * (head_information + head_information.transpose());
  const Node& head = nodes_[size_t(node_count_ - 1)];
  Block cov = head_info_.ldlt().solve(Block::Identity());
  if (!cov.allFinite()) cov = Block::Identity() * 1e6;
  const double dt = double(head_t_ns_ - head.t_ns) * kNs;
  Block f = Block::Identity();
  f.template topRightCorner<D, D>().diagonal().setConstant(dt);
  head_x_ = f * head.x;
  head_cov_ = f * cov * f.transpose() + ProcessNoise(dt);
  FloorUnobservedDoubt();
}

template <int D>
void WindowEstimator<D>::FloorUnobservedDoubt() {
  const Node& head = nodes_[size_t(node_count_ - 1)];
  if (head.hold == 0) {
    doubt_active_ = false;
    // The speed the tag had: the fastest over-determined node in the window (the head's own
    // velocity may already have lost some of it to a bad range as the geometry degrades).
    last_speed_mps_ = head_x_.template tail<D>().norm();
    for (int k = 0; k < node_count_; ++k) {
      if (nodes_[size_t(k)].hold == 0) last_speed_mps_ = std::max(last_speed_mps_, nodes_[size_t(k)].x.template tail<D>().norm());
    }
    return;
  }
  const bool still = head.hold == 2;
  const double min_speed = double(settings_.init_velocity_sigma_mps) / 2;
  const auto spread = [&](int64_t t_ns) {
    const double since = std::max(0.0, double(t_ns - doubt_since_ns_) * kNs);
    const double s = doubt_speed_mps_ * since;
    return doubt_var_m2_ + s * s + (doubt_still_ ? double(settings_.hold_diffusion_m2ps) * since : 0.0);
  };
  if (!doubt_active_) {
    doubt_active_ = true;
    doubt_since_ns_ = head_t_ns_;
    doubt_var_m2_ = head_cov_.template topLeftCorner<D, D>().trace() / D;
    doubt_speed_mps_ = still ? 0.0 : std::max(min_speed, last_speed_mps_);
    doubt_still_ = still;
  } else if (still != doubt_still_) {
    // Stopped: the doubt stops growing ballistically (it diffuses); moving again: it grows anew.
    doubt_var_m2_ = spread(head_t_ns_);
    doubt_since_ns_ = head_t_ns_;
    // A range that stays steady does not prove a stop (the tag may move along its circle): when
    // it changes again the tag is taken to move at the speed it had before.
    doubt_speed_mps_ = still ? 0.0 : std::max(min_speed, last_speed_mps_);
    doubt_still_ = still;
  }
  const double floor = std::min(spread(head_t_ns_), bounds_cap_m2_);
  // Directions observed by the anchors heard within sparse_window_s (unit range gradients; less
  // than 5 % of the strongest eigenvalue counts as unobserved).
  using Mat = Eigen::Matrix<double, D, D>;
  Mat gram = Mat::Zero();
  const int64_t since = head_t_ns_ - ToNs(window_.sparse_window_s);
  const Eigen::Vector3d p = Position3(head_x_, 0);
  for (uint16_t i = 0; i < anchors_->size(); ++i) {
    const AcquisitionBuffer::Entry& e = buffer_.at(i);
    if (!e.valid || e.t_ns < since || e.t_ns > head_t_ns_) continue;
    const Pos g = (p - anchors_->at(i).position).template head<D>();
    if (g.norm() > 1e-3) gram.noalias() += (g / g.norm()) * (g / g.norm()).transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Mat> eig(gram);
  const double top = eig.eigenvalues()(D - 1);
  for (int k = 0; k < D; ++k) {
    if (top > 0 && eig.eigenvalues()(k) > 0.05 * top) continue;  // observed
    Pos u = eig.eigenvectors().col(k);
    if constexpr (D == 3) {
      // The height is held while under-determined (NodeFactors): the doubt is horizontal.
      u(2) = 0;
      if (u.norm() < 0.5) continue;
      u.normalize();
    }
    const double have = u.dot(head_cov_.template topLeftCorner<D, D>() * u);
    if (have < floor) head_cov_.template topLeftCorner<D, D>() += (floor - have) * (u * u.transpose());
  }
}

template <int D>
void WindowEstimator<D>::AdaptSigma(const StoredRange& r, int64_t t_ns) {
  // Pre-fit residual against the head state predicted to the range's time.
  const double dt = double(t_ns - head_t_ns_) * kNs;
  Block f = Block::Identity();
  f.template topRightCorner<D, D>().diagonal().setConstant(dt);
  const State x = f * head_x_;
  const Block p = f * head_cov_ * f.transpose() + ProcessNoise(dt);
  const Eigen::Vector3d d = Position3(x, 0) - anchors_->at(r.anchor).position;
  const double pred = d.norm();
  if (pred < kMinJacobianRange_m) return;
  Eigen::Matrix<double, S, 1> j = Eigen::Matrix<double, S, 1>::Zero();
  j.template head<D>() = d.template head<D>() / pred;
  const double hph = j.dot(p * j);
  const double scale = double(r.sigma_scale);
  const double e = (double(r.range_m) - pred) / scale;
  const double total = sigma_m_ * sigma_m_ + hph / (scale * scale);
  // Trimmed at 2.5 sigma (E[z^2 | |z| < 2.5] = 0.911 for a Gaussian): outliers and a long-biased
  // anchor do not inflate it; the real spread of the inliers does.
  if (e * e > 6.25 * total) return;
  const double u = e * e / 0.911 - hph / (scale * scale);
  const double alpha = 1.0 / window_.sigma_memory_ranges;
  double s2 = (1 - alpha) * sigma_m_ * sigma_m_ + alpha * u;
  const double lo = window_.min_sigma_m;
  const double hi = window_.max_sigma_factor * settings_.range_sigma_m;
  s2 = std::clamp(s2, lo * lo, hi * hi);
  sigma_m_ = std::sqrt(s2);
}

template <int D>
void WindowEstimator<D>::Marginalise() {
  // Node 0's factors at the current solution, and its motion factor to node 1.
  const State& x0 = nodes_[0].x;
  const State& x1 = nodes_[1].x;
  Block a = Block::Zero(), c = Block::Zero(), lower = Block::Zero();
  State b0 = State::Zero(), b1 = State::Zero();
  NodeFactors(0, 0, x0, &a, &b0);
  MotionFactor(0, x0, x1, &a, &c, &lower, &b0, &b1);
  const Eigen::LDLT<Block> ldlt(a);
  Block info = c - lower * ldlt.solve(lower.transpose());
  const State rhs = b1 - lower * ldlt.solve(b0);
  info = 0.5 * (info + info.transpose());
  const State mean = x1 + info.ldlt().solve(rhs);
  if (info.allFinite() && mean.allFinite()) {
    prior_info_ = info;
    prior_mean_ = mean;
  } else {
    // Numerically lost: keep node 1 with a wide prior rather than a broken one.
    prior_mean_ = x1;
    prior_info_ = Block::Identity() * 1e-2;
  }
  if (sink_ != nullptr) {
    SmoothedNode out;
    out.t_ns = nodes_[0].t_ns;
    out.dimensions = D;
    out.x.template head<D>() = x0.template head<D>();
    out.x.template segment<D>(3) = x0.template tail<D>();
    sink_(sink_context_, out);
  }
  LearnBiases(0, nodes_[0]);
  const int drop = nodes_[0].ranges;
  std::copy(ranges_.begin() + drop, ranges_.begin() + range_count_, ranges_.begin());
  range_count_ -= drop;
  std::copy(nodes_.begin() + 1, nodes_.begin() + node_count_, nodes_.begin());
  --node_count_;
  ++window_counters_.marginalised;
}

template <int D>
void WindowEstimator<D>::LearnBiases(int first_range, const Node& node) {
  if (!(settings_.bias_learn_s > 0) || node.hold != 0 || node.ranges == 0) return;
  // At one place a residual cannot tell an anchor's bias from the geometry, only many places can.
  // Moving (its smoothed velocity above still_speed_mps).
  if (node.x.template tail<D>().norm() < window_.still_speed_mps) return;
  std::array<bool, kMaxAnchors> seen{};
  int distinct = 0;
  double z2 = 0;
  for (int i = 0; i < node.ranges; ++i) {
    const StoredRange& r = ranges_[size_t(first_range + i)];
    const double pred = (Position3(node.x, r.dt_s) - anchors_->at(r.anchor).position).norm();
    const double z = (double(r.range_m) - pred) / (sigma_m_ * double(r.sigma_scale));
    if (SkewedLoss(z, window_).weight < 1) return;  // an outlier in it: the fit is not to be trusted
    z2 += z * z;
    if (!seen[r.anchor]) {
      seen[r.anchor] = true;
      ++distinct;
    }
  }
  if (distinct <= D || z2 / node.ranges >= kBiasLearnMaxNis) return;
  for (int i = 0; i < node.ranges; ++i) {
    const StoredRange& r = ranges_[size_t(first_range + i)];
    const int64_t t = node.t_ns + ToNs(double(r.dt_s));
    const double post = double(r.range_m) - (Position3(node.x, r.dt_s) - anchors_->at(r.anchor).position).norm();
    // An anchor heard again after a gap learns at its usual pace, not in one step.
    const uint32_t now = uint32_t(uint64_t(t) / 100'000);
    const uint32_t since = now - bias_t_100us_[r.anchor];  // modulo 2^32
    const bool later = bias_seen_[r.anchor] && since != 0 && since < 0x8000'0000u;
    const double dt = later ? std::min(kBiasLearnMaxStepS, double(since) * 1e-4) : kBiasLearnMaxStepS;
    bias_t_100us_[r.anchor] = now;
    bias_seen_[r.anchor] = true;
    const double a = dt / (double(settings_.bias_learn_s) + dt);
    const double pull = dt / (double(settings_.bias_prior_s) + dt);
    double b = double(bias_m_[r.anchor]);
    b += a * post - pull * b;
    bias_m_[r.anchor] = float(std::clamp(b, double(settings_.bias_min_m), double(settings_.bias_max_m)));
    ++window_counters_.bias_samples;
  }
}

template <int D>
void WindowEstimator<D>::FlushSmoothed() {
  if (sink_ == nullptr || !has_fix_) return;
  for (int k = 0; k < node_count_; ++k) {
    SmoothedNode out;
    out.t_ns = nodes_[size_t(k)].t_ns;
    out.dimensions = D;
    out.x.template head<D>() = nodes_[size_t(k)].x.template head<D>();
    out.x.template segment<D>(3) = nodes_[size_t(k)].x.template tail<D>();
    sink_(sink_context_, out);
  }
}

template <int D>
uint8_t WindowEstimator<D>::SparseHold(int64_t t_ns) const {
  const int64_t since = t_ns - ToNs(window_.sparse_window_s);
  std::array<bool, kMaxAnchors> heard{};
  int distinct = 0;
  for (uint16_t i = 0; i < anchors_->size(); ++i) {
    const AcquisitionBuffer::Entry& e = buffer_.at(i);
    if (e.valid && e.t_ns >= since && e.t_ns <= t_ns) {
      heard[i] = true;
      ++distinct;
    }
  }
  if (distinct >= D) return 0;
  // Still: every heard anchor's range changes by less than still_speed_mps (least-squares slope
  // over the window's ranges since `since`, allowing two sigmas of its noise).
  bool still = true;
  for (uint16_t a = 0; a < anchors_->size() && still; ++a) {
    if (!heard[a]) continue;
    double n = 0, st = 0, sr = 0, stt = 0, str = 0;
    int idx = 0;
    for (int k = 0; k < node_count_; ++k) {
      const Node& node = nodes_[size_t(k)];
      for (int i = 0; i < node.ranges; ++i, ++idx) {
        const StoredRange& r = ranges_[size_t(idx)];
        const int64_t t = node.t_ns + ToNs(double(r.dt_s));
        if (r.anchor != a || t < since) continue;
        const double ts = double(t - since) * kNs;
        n += 1;
        st += ts;
        sr += double(r.range_m);
        stt += ts * ts;
        str += ts * double(r.range_m);
      }
    }
    const double var_t = stt - st * st / std::max(n, 1.0);
    if (n < 3 || var_t < 0.01) continue;  // too little to tell: no evidence of motion
    const double slope = (str - st * sr / n) / var_t;
    const double slope_sigma = sigma_m_ / std::sqrt(var_t);
    if (std::abs(slope) > std::max(window_.still_speed_mps, 2 * slope_sigma)) still = false;
  }
  if (still) return 2;
  // Moving: the velocity decays; with at most one anchor (a range circle/sphere: nothing observes
  // the motion along it) also a zero-velocity prior. With two anchors in 3-D the ranges still
  // observe the motion across their circle and the prior would only make the track lag.
  return distinct <= 1 ? 3 : 1;
}

template <int D>
void WindowEstimator<D>::OpenNode(int64_t t_ns) {
  while (node_count_ >= 2 &&
         (node_count_ >= kMaxWindowNodes || double(t_ns - nodes_[0].t_ns) * kNs > window_.window_s)) {
    Marginalise();
  }
  const Node& last = nodes_[size_t(node_count_ - 1)];
  Node n;
  n.t_ns = t_ns;
  n.hold = SparseHold(t_ns);
  const Motion m = MotionBetween(double(t_ns - last.t_ns) * kNs, n.hold == 1 || n.hold == 3);
  n.x = m.f * last.x;
  for (int d = 0; d < D; ++d) n.tie[size_t(d)] = float(n.x(d));
  if (n.hold == 2) ++window_counters_.held_nodes;
  if (n.hold == 1 || n.hold == 3) ++window_counters_.damped_nodes;
  nodes_[size_t(node_count_++)] = n;
  pending_full_ = true;
}

template <int D>
bool WindowEstimator<D>::AddToWindow(const RangeObservation& obs, double range_m, double sigma_scale) {
  const Node& head = nodes_[size_t(node_count_ - 1)];
  if (obs.t_ns < head.t_ns) return false;
  const double since_head = double(obs.t_ns - head.t_ns) * kNs;
  if (since_head >= kNewNodeFraction * window_.node_spacing_s) {
    OpenNode(obs.t_ns);
  } else if (range_count_ >= kMaxWindowRanges) {
    if (obs.t_ns == head.t_ns) return false;  // cannot open a node at the head's own time
    OpenNode(obs.t_ns);
  }
  while (range_count_ >= kMaxWindowRanges && node_count_ >= 2) Marginalise();
  if (range_count_ >= kMaxWindowRanges) return false;
  Node& node = nodes_[size_t(node_count_ - 1)];
  StoredRange r;
  r.dt_s = float(double(obs.t_ns - node.t_ns) * kNs);
  r.range_m = float(range_m);
  r.sigma_scale = float(sigma_scale);
  r.anchor = obs.anchor_index;
  AdaptSigma(r, obs.t_ns);
  ranges_[size_t(range_count_++)] = r;
  ++node.ranges;
  ++window_seq_;
  return true;
}

template <int D>
bool WindowEstimator<D>::InBounds(const Eigen::Vector3d& p) const {
  if (!have_bounds_) return true;
  if constexpr (D == 2) {
    return bounds_.ContainsFloor(Vector2(p.x(), p.y()), window_.bounds_margin_m);
  } else {
    return bounds_.Contains(p, window_.bounds_margin_m);
  }
}

template <int D>
bool WindowEstimator<D>::TwoAnchorFix(int64_t t_ns, Eigen::Vector3d* position, Eigen::Matrix3d* covariance) const {
  if (D != 2 || !have_bounds_ || !bounds_.has_floor()) return false;
  const int64_t window_ns = ToNs(settings_.init_window_s);
  std::array<uint16_t, 2> idx{};
  int count = 0;
  for (uint16_t i = 0; i < anchors_->size(); ++i) {
    const AcquisitionBuffer::Entry& e = buffer_.at(i);
    if (!e.valid || e.t_ns > t_ns || t_ns - e.t_ns > window_ns) continue;
    if (count == 2) return false;  // three or more: Acquire's job
    idx[size_t(count++)] = i;
  }
  if (count != 2) return false;
  const double h = settings_.fixed_height_m;
  Eigen::Vector2d c[2];
  double r[2];
  for (int i = 0; i < 2; ++i) {
    const Vector3& a = anchors_->at(idx[size_t(i)]).position;
    c[i] = Eigen::Vector2d(a.x(), a.y());
    const double range = buffer_.at(idx[size_t(i)]).range_m;
    r[i] = std::sqrt(std::max(0.0, range * range - (a.z() - h) * (a.z() - h)));
  }
  const Eigen::Vector2d d = c[1] - c[0];
  const double dist = d.norm();
  if (dist < 0.1) return false;
  const double along = (dist * dist + r[0] * r[0] - r[1] * r[1]) / (2 * dist);
  const double across2 = r[0] * r[0] - along * along;
  if (across2 < -0.25) return false;  // the circles miss each other by far: inconsistent ranges
  const double across = std::sqrt(std::max(0.0, across2));
  if (across < 0.2) return false;  // on the anchors' line: the two solutions are one, badly conditioned
  const Eigen::Vector2d u = d / dist;
  const Eigen::Vector2d n(-u.y(), u.x());
  const Eigen::Vector2d base = c[0] + along * u;
  const Eigen::Vector3d cand[2] = {{(base + across * n).x(), (base + across * n).y(), h},
                                   {(base - across * n).x(), (base - across * n).y(), h}};
  const bool in0 = InBounds(cand[0]), in1 = InBounds(cand[1]);
  if (in0 == in1) return false;  // both or neither: the bounds do not decide
  *position = in0 ? cand[0] : cand[1];
  // Covariance from the two range gradients at the fix (sigma = range_sigma_m).
  Eigen::Matrix2d j;
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector2d g = position->head<2>() - c[i];
    j.row(i) = (g / std::max(g.norm(), 1e-3)).transpose();
  }
  const double s2 = double(settings_.range_sigma_m) * double(settings_.range_sigma_m);
  const Eigen::Matrix2d info = j.transpose() * j / s2 + Eigen::Matrix2d::Identity() * 1e-2;
  covariance->setZero();
  covariance->topLeftCorner<2, 2>() = info.inverse();
  return true;
}

template <int D>
void WindowEstimator<D>::InitialiseAt(int64_t t_ns, const Eigen::Vector3d& position, const Eigen::Matrix3d& covariance) {
  DropFix();
  Node n;
  n.t_ns = t_ns;
  n.x.template head<D>() = position.template head<D>();
  nodes_[0] = n;
  node_count_ = 1;
  range_count_ = 0;
  prior_mean_ = n.x;
  prior_info_.setZero();
  const Eigen::Matrix<double, D, D> pc = covariance.template topLeftCorner<D, D>() +
                                         Eigen::Matrix<double, D, D>::Identity() * 1e-6;
  prior_info_.template topLeftCorner<D, D>() = pc.inverse();
  const double v = settings_.init_velocity_sigma_mps;
  prior_info_.template bottomRightCorner<D, D>().diagonal().setConstant(1.0 / (v * v));
  head_t_ns_ = t_ns;
  has_fix_ = true;
  last_fused_ns_ = t_ns;
  pending_full_ = false;
  SetHead(prior_info_);
  ++counters_.acquisitions;
}

template <int D>
bool WindowEstimator<D>::TryAcquire(int64_t t_ns) {
  const Result<Acquisition> acq = Acquire(buffer_, *anchors_, t_ns, settings_, have_bounds_ ? &bounds_ : nullptr);
  if (acq.ok() && InBounds(acq->solution.position.template cast<double>())) {
    const MultilaterationSolution& sol = acq->solution;
    const double motion = settings_.init_velocity_sigma_mps * acq->time_span_s / 2;
    InitialiseAt(t_ns, sol.position.template cast<double>(),
                 sol.covariance.template cast<double>() + Eigen::Matrix3d::Identity() * (motion * motion));
    return true;
  }
  Eigen::Vector3d p;
  Eigen::Matrix3d cov;
  if (TwoAnchorFix(t_ns, &p, &cov)) {
    const double motion = settings_.init_velocity_sigma_mps * settings_.init_window_s / 2;
    InitialiseAt(t_ns, p, cov + Eigen::Matrix3d::Identity() * (motion * motion));
    return true;
  }
  return false;
}

template <int D>
double WindowEstimator<D>::HeadSigma() const {
  return std::sqrt(std::max(0.0, head_cov_.template topLeftCorner<D, D>().trace()));
}

template <int D>
void WindowEstimator<D>::CheckRecovery(int64_t t_ns) {
  if (!has_fix_) return;
  // Nothing fused for gate_recovery_s while ranges arrive: the track is wrong; start again.
  if (double(t_ns - last_fused_ns_) * kNs > settings_.gate_recovery_s) {
    DropFix();
    TryAcquire(t_ns);
    return;
  }
  // An uncertain track (after an under-determined stretch): a fresh fix is worth more.
  const double sigma = HeadSigma();
  if (sigma > settings_.reacquire_sigma_m) {
    const Result<Acquisition> acq = Acquire(buffer_, *anchors_, t_ns, settings_, have_bounds_ ? &bounds_ : nullptr);
    if (acq.ok() && InBounds(acq->solution.position.template cast<double>()) &&
        std::sqrt(double(acq->solution.covariance.trace())) < 0.5 * sigma) {
      TryAcquire(t_ns);
    }
  }
}

template <int D>
void WindowEstimator<D>::FillStatus(const StoredRange& r, const State& x, MeasurementStatus* st) const {
  const Eigen::Vector3d p = Position3(x, r.dt_s);
  const double pred = (p - anchors_->at(r.anchor).position).norm();
  const double sigma = sigma_m_ * double(r.sigma_scale);
  const double e = double(r.range_m) - pred;
  const Robust rob = SkewedLoss(e / sigma, window_);
  st->observation_m = Scalar(r.range_m);
  st->predicted_m = Scalar(pred);
  st->innovation_m = Scalar(e);
  st->innovation_variance_m2 = Scalar(sigma * sigma);
  st->measurement_sigma_m = Scalar(sigma);
  st->test_ratio = Scalar((e / sigma) * (e / sigma) / (settings_.gate_sigma * settings_.gate_sigma));
  st->result = rob.weight >= window_.reject_weight ? MeasurementResult::kFused : MeasurementResult::kRejectedGate;
}

template <int D>
MeasurementStatus WindowEstimator<D>::Update(const RangeObservation& obs) {
  MeasurementStatus st;
  UpdateBatch(&obs, 1, &st);
  return st;
}

template <int D>
size_t WindowEstimator<D>::UpdateBatch(const RangeObservation* obs, size_t n, MeasurementStatus* statuses) {
  constexpr size_t kMaxBatch = 64;
  std::array<uint64_t, kMaxBatch> seq{};  // window sequence number + 1 of each range (0: not in it)
  std::array<MeasurementStatus, kMaxBatch> local;
  size_t fused = 0;
  for (size_t from = 0; from < n; from += kMaxBatch) {
    const size_t count = std::min(kMaxBatch, n - from);
    const uint64_t seq0 = window_seq_;
    bool any = false;
    int64_t t_last = 0;
    for (size_t i = 0; i < count; ++i) {
      const RangeObservation& o = obs[from + i];
      MeasurementStatus& st = local[i];
      st = MeasurementStatus{};
      st.t_ns = o.t_ns;
      st.anchor_index = o.anchor_index;
      seq[i] = 0;
      if (o.anchor_index >= anchors_->size()) {
        st.result = MeasurementResult::kUnknownAnchor;
        continue;
      }
      if (!std::isfinite(o.range_m) || o.range_m < settings_.min_range_m || o.range_m > settings_.max_range_m) {
        st.result = MeasurementResult::kRejectedImplausible;
        continue;
      }
      if (have_range_time_ && o.t_ns < last_range_ns_) {
        st.result = MeasurementResult::kRejectedStale;
        continue;
      }
      if (has_fix_ && double(o.t_ns - last_range_ns_) * kNs > settings_.track_timeout_s) DropFix();
      have_range_time_ = true;
      last_range_ns_ = o.t_ns;
      t_last = o.t_ns;
      const NlosAssessment nlos = AssessNlos(o.rx_minus_fp_db, settings_);
      st.nlos_suspected = nlos.suspected;
      if (nlos.reject) {
        st.result = MeasurementResult::kRejectedNlos;
        continue;
      }
      const Anchor& a = anchors_->at(o.anchor_index);
      const double range = double(o.range_m) - (settings_.use_anchor_bias ? double(a.range_bias_m) : 0.0) -
                           double(bias_m_[o.anchor_index]);
      st.observation_m = Scalar(range);
      st.measurement_sigma_m = Scalar(sigma_m_ * nlos.sigma_scale);
      buffer_.Record(o.anchor_index, o.t_ns, Scalar(range), Scalar(settings_.range_sigma_m * nlos.sigma_scale));
      st.result = MeasurementResult::kBuffered;
      if (!has_fix_) continue;
      if (!AddToWindow(o, range, nlos.sigma_scale)) {
        st.result = MeasurementResult::kRejectedStale;
        continue;
      }
      seq[i] = window_seq_;
      any = true;
    }
    if (!has_fix_ && t_last != 0) TryAcquire(t_last);
    if (has_fix_ && any) {
      head_t_ns_ = std::max(head_t_ns_, t_last);
      // Without a new node every range of the batch joined the head node: they are the last ones.
      const int added = int(window_seq_ - seq0);
      if (pending_full_ || added > nodes_[size_t(node_count_ - 1)].ranges) {
        FullSolve();
      } else {
        HeadUpdate(range_count_ - added);
      }
      // Statuses of this batch's ranges at the solution.
      const uint64_t window_first_seq = window_seq_ - uint64_t(range_count_);  // seq of ranges_[0] is +1
      Scratch<D>& s = GetScratch<D>();
      int idx = 0;
      for (int k = 0; k < node_count_; ++k) {
        s.first[size_t(k)] = idx;
        idx += nodes_[size_t(k)].ranges;
      }
      bool fused_any = false;
      for (size_t i = 0; i < count; ++i) {
        if (seq[i] == 0 || seq[i] <= window_first_seq) continue;
        const int r = int(seq[i] - window_first_seq - 1);
        int k = node_count_ - 1;
        while (k > 0 && s.first[size_t(k)] > r) --k;
        FillStatus(ranges_[size_t(r)], nodes_[size_t(k)].x, &local[i]);
        ++window_counters_.ranges_in_window;
        const double w = SkewedLoss(double(local[i].innovation_m) / double(local[i].measurement_sigma_m), window_).weight;
        if (w < 0.5) ++window_counters_.down_weighted;
        if (local[i].result == MeasurementResult::kFused) fused_any = true;
      }
      if (fused_any) last_fused_ns_ = t_last;
      // Under-determined and lost along the unobserved direction: no fix is better than a guess.
      if (nodes_[size_t(node_count_ - 1)].hold != 0 && HeadSigma() > double(settings_.lost_max_sigma_m)) {
        ++window_counters_.too_uncertain;
        DropFix();
      }
      CheckRecovery(t_last);
    }
    for (size_t i = 0; i < count; ++i) {
      counters_.Count(local[i].result);
      if (local[i].result == MeasurementResult::kFused) ++fused;
      if (statuses != nullptr) statuses[from + i] = local[i];
    }
  }
  return fused;
}

template <int D>
TrackState WindowEstimator<D>::state() const {
  return PredictTo(head_t_ns_);
}

template <int D>
TrackState WindowEstimator<D>::PredictTo(int64_t t_ns) const {
  TrackState s;
  s.t_ns = t_ns;
  if (!has_fix_) return s;
  const double dt = double(t_ns - head_t_ns_) * kNs;
  Block f = Block::Identity();
  f.template topRightCorner<D, D>().diagonal().setConstant(dt);
  const State x = f * head_x_;
  const Block p = dt == 0 ? head_cov_ : Block(f * head_cov_ * f.transpose() + ProcessNoise(dt));
  s.position = Position3(x, 0).template cast<Scalar>();
  s.velocity.setZero();
  s.velocity.template head<D>() = x.template tail<D>().template cast<Scalar>();
  s.position_covariance.setZero();
  s.position_covariance.template topLeftCorner<D, D>() = p.template topLeftCorner<D, D>().template cast<Scalar>();
  s.flags = kTrackHasFix;
  if (D == 2) s.flags |= kTrackFixedHeight;
  if (double(t_ns - last_fused_ns_) * kNs > settings_.coast_flag_s) s.flags |= kTrackCoasting;
  return s;
}

template class WindowEstimator<2>;
template class WindowEstimator<3>;

static_assert(sizeof(WindowEstimator<3>) <= kWindowBytesLimit, "a tag's window state must fit kWindowBytesLimit");
static_assert(sizeof(WindowEstimator<2>) <= kWindowBytesLimit, "a tag's window state must fit kWindowBytesLimit");

}  // namespace uwb
