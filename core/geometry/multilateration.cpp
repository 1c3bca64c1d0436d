#include "core/geometry/multilateration.h"

#include <Eigen/Cholesky>
#include <cmath>

#include "core/geometry/anchor_geometry.h"
#include "core/geometry/information.h"

namespace uwb {
namespace {

template <int D>
using Vec = Eigen::Matrix<Scalar, D, 1>;
template <int D>
using Mat = Eigen::Matrix<Scalar, D, D>;

// The problem in normalised coordinates q = (p - centroid) / scale; ranges and sigmas scale alike,
// so sigma-normalised residuals (and the chi-square) are the same as in metres.
struct Problem {
  const MultilaterationInput* in;
  AnchorFrame frame;
  Scalar fixed_z = 0;  // normalised fixed height (2D)

  size_t count() const { return in->count; }
  Vector3 Anchor(size_t i) const { return (in->anchor_positions[i] - frame.centroid) / frame.scale; }
  Scalar Range(size_t i) const { return in->ranges_m[i] / frame.scale; }
  Scalar SigmaM(size_t i) const { return in->sigmas_m ? in->sigmas_m[i] : in->default_sigma_m; }
  Scalar Sigma(size_t i) const { return SigmaM(i) / frame.scale; }
};

template <int D>
Vector3 Lift(const Vec<D>& x, Scalar z) {
  if constexpr (D == 3) {
    (void)z;
    return x;
  } else {
    return Vector3(x(0), x(1), z);
  }
}

// A tag closer than this (normalised) to an anchor gives that anchor no direction.
constexpr Scalar kMinDistance = Scalar(1e-6);

template <int D>
struct Linearisation {
  Mat<D> h = Mat<D>::Zero();  // J^T J (sigma-weighted)
  Vec<D> g = Vec<D>::Zero();  // J^T r
  Scalar cost = 0;            // r^T r: chi-square
};

template <int D>
Linearisation<D> Linearise(const Problem& p, const Vec<D>& x) {
  Linearisation<D> lin;
  const Vector3 pos = Lift<D>(x, p.fixed_z);
  for (size_t i = 0; i < p.count(); ++i) {
    const Vector3 diff = pos - p.Anchor(i);
    const Scalar d = diff.norm();
    const Scalar s = p.Sigma(i);
    const Scalar r = (d - p.Range(i)) / s;
    lin.cost += r * r;
    if (d > kMinDistance) {
      const Vec<D> j = diff.template head<D>() / (d * s);
      lin.h += j * j.transpose();
      lin.g += j * r;
    }
  }
  return lin;
}

template <int D>
Scalar Cost(const Problem& p, const Vec<D>& x) {
  const Vector3 pos = Lift<D>(x, p.fixed_z);
  Scalar cost = 0;
  for (size_t i = 0; i < p.count(); ++i) {
    const Scalar r = ((pos - p.Anchor(i)).norm() - p.Range(i)) / p.Sigma(i);
    cost += r * r;
  }
  return cost;
}

template <int D>
struct LmOutcome {
  Vec<D> x = Vec<D>::Zero();
  Scalar cost = 0;
  int iterations = 0;
  bool converged = false;
};

// Levenberg-Marquardt with Marquardt's diagonal scaling. Converged when a step (accepted, or rejected
// because no shorter step along it lowers the cost) is shorter than `tolerance` (normalised).
template <int D>
LmOutcome<D> RunLm(const Problem& p, const Vec<D>& start, int max_iterations, Scalar tolerance) {
  LmOutcome<D> out;
  out.x = start;
  Linearisation<D> lin = Linearise<D>(p, out.x);
  Scalar lambda = Scalar(1e-3);
  for (int it = 1; it <= max_iterations; ++it) {
    out.iterations = it;
    Mat<D> a = lin.h;
    for (int k = 0; k < D; ++k) a(k, k) += lambda * (lin.h(k, k) + Scalar(1e-6));
    const Vec<D> step = a.ldlt().solve(-lin.g);
    if (!step.allFinite()) break;
    const Scalar step_norm = step.norm();
    const Vec<D> candidate = out.x + step;
    const Scalar candidate_cost = Cost<D>(p, candidate);
    if (candidate_cost < lin.cost) {
      out.x = candidate;
      lin = Linearise<D>(p, out.x);
      lambda = std::fmax(lambda * Scalar(0.1), Scalar(1e-9));
    } else {
      lambda *= Scalar(10);
    }
    if (step_norm < tolerance) {
      out.converged = true;
      break;
    }
  }
  out.cost = lin.cost;
  return out;
}

// Linear least squares from differences of squared ranges (anchors are centred, so sum q_i = 0):
// q_i . x = (|q_i|^2 - rho_i^2)/2 + const  ->  (sum q q^T) x = sum q_i (|q_i|^2 - rho_i^2) / 2.
// In 2D rho_i^2 is the horizontal part rho_i^2 - (z - z_i)^2.
template <int D>
bool LinearStart(const Problem& p, Vec<D>* x) {
  Mat<D> m = Mat<D>::Zero();
  Vec<D> b = Vec<D>::Zero();
  for (size_t i = 0; i < p.count(); ++i) {
    const Vector3 q3 = p.Anchor(i);
    const Vec<D> q = q3.template head<D>();
    Scalar rho2 = p.Range(i) * p.Range(i);
    if constexpr (D == 2) {
      const Scalar dz = p.fixed_z - q3(2);
      rho2 -= dz * dz;
    }
    m += q * q.transpose();
    b += q * ((q.squaredNorm() - rho2) / Scalar(2));
  }
  const Vec<D> sol = m.ldlt().solve(b);
  // Far outside the anchor layout the linear answer is not a useful start.
  if (!sol.allFinite() || sol.norm() > Scalar(10)) return false;
  *x = sol;
  return true;
}

// Which side of the anchors' mean height the height range puts the tag on (3D): -1 below, +1 above,
// 0 undecided (no range, a plane far from horizontal, or a range reaching within the margin of it).
int HeightSide(const Problem& p, const MultilaterationOptions& o) {
  if (!o.has_height_range || std::abs(p.frame.plane_normal.z()) < Scalar(0.9)) return 0;
  const Scalar plane_z = p.frame.centroid.z();
  if (o.z_max_m < plane_z - o.height_side_margin_m) return -1;
  if (o.z_min_m > plane_z + o.height_side_margin_m) return 1;
  return 0;
}

bool InHeightRange(const MultilaterationOptions& o, Scalar z_m) {
  return z_m >= o.z_min_m - o.height_side_margin_m && z_m <= o.z_max_m + o.height_side_margin_m;
}

// Start for (nearly) coplanar, near-horizontal anchors: x y from the linear system in the plane (the
// squared height cancels out of the range differences), then the height from the mean of
// rho_i^2 - |xy - q_i|^2 on the side `side` of the plane (at least half a spread off it).
Vec<3> CoplanarStart(const Problem& p, int side) {
  Problem flat = p;
  flat.fixed_z = 0;
  Vec<2> xy = Vec<2>::Zero();
  if (!LinearStart<2>(flat, &xy)) xy.setZero();
  Scalar h2 = 0;
  for (size_t i = 0; i < p.count(); ++i) {
    const Vector3 q = p.Anchor(i);
    h2 += p.Range(i) * p.Range(i) - (xy - q.head<2>()).squaredNorm();
  }
  h2 /= static_cast<Scalar>(p.count());
  const Scalar h = std::sqrt(std::fmax(h2, Scalar(0.25)));
  return Vec<3>(xy(0), xy(1), Scalar(side) * h);
}

template <int D>
Vec<D> StartPoint(const Problem& p, const MultilaterationOptions& o, int side) {
  if (o.has_initial_guess) {
    return ((o.initial_guess - p.frame.centroid) / p.frame.scale).template head<D>();
  }
  if constexpr (D == 3) {
    if (p.frame.coplanar && side != 0) return CoplanarStart(p, side);
  }
  Vec<D> x;
  if (LinearStart<D>(p, &x)) return x;
  x = Vec<D>::Zero();
  if constexpr (D == 3) x(2) = Scalar(side > 0 ? 1 : -1);  // one spread off the anchors' mean height
  return x;
}

struct Uncertainty {
  Matrix3 covariance = Matrix3::Zero();  // m^2
  DilutionOfPrecision dop;
};

template <int D>
Result<Uncertainty> UncertaintyAt(const Problem& p, const Vec<D>& x, Scalar max_condition) {
  Mat<D> info = Mat<D>::Zero();
  Mat<D> unit_info = Mat<D>::Zero();
  const Vector3 pos = Lift<D>(x, p.fixed_z);
  for (size_t i = 0; i < p.count(); ++i) {
    const Vector3 diff = pos - p.Anchor(i);
    const Scalar d = diff.norm();
    if (d <= kMinDistance) continue;
    const Vec<D> u = diff.template head<D>() / d;
    const Mat<D> uut = u * u.transpose();
    const Scalar s = p.SigmaM(i);
    info += uut / (s * s);
    unit_info += uut;
  }
  const Result<Mat<D>> cov = InvertInformation(info, max_condition);
  if (!cov.ok()) return cov.status();
  const Result<Mat<D>> unit_cov = InvertInformation(unit_info, max_condition);
  if (!unit_cov.ok()) return unit_cov.status();
  Uncertainty u;
  u.covariance.template topLeftCorner<D, D>() = *cov;
  u.dop = DopFromCovariance(*unit_cov);
  return u;
}

template <int D>
Result<MultilaterationSolution> Solve(const Problem& p, const MultilaterationOptions& o) {
  const Scalar scale = p.frame.scale;
  const Scalar tolerance = o.step_tolerance / scale;
  const int side = D == 3 ? HeightSide(p, o) : 0;
  if (p.frame.coplanar && side == 0) {
    return Status(StatusCode::kDegenerate,
                  "multilateration: anchors coplanar, z has a mirror ambiguity (use 2D fixed height, or "
                  "give a height range on one side of the anchors)");
  }
  LmOutcome<D> best = RunLm<D>(p, StartPoint<D>(p, o, side), o.max_iterations, tolerance);
  if (!best.converged) {
    return Status(StatusCode::kNotConverged, "multilateration: iteration limit reached");
  }
  if constexpr (D == 3) {
    // The descent may cross the anchors' plane: on the wrong side of a known height range, restart
    // from the mirror image.
    const Vector3 n = p.frame.plane_normal;
    const auto height_m = [&](const Vec<3>& x) { return x(2) * scale + p.frame.centroid.z(); };
    if (side != 0 && !InHeightRange(o, height_m(best.x))) {
      const Vec<3> mirror = best.x - Scalar(2) * n.dot(best.x) * n;
      const LmOutcome<3> alt = RunLm<3>(p, mirror, o.max_iterations, tolerance);
      if (alt.converged && InHeightRange(o, height_m(alt.x))) best = alt;
    }
  }
  Result<Uncertainty> unc = UncertaintyAt<D>(p, best.x, o.max_condition_number);
  if (!unc.ok()) return unc.status();

  if constexpr (D == 3) {
    const Vector3 n = p.frame.plane_normal;
    const Vector3 mirror = best.x - Scalar(2) * n.dot(best.x) * n;
    // A mirror the height range excludes is no ambiguity.
    const bool mirror_excluded = side != 0 && !InHeightRange(o, mirror(2) * scale + p.frame.centroid.z());
    if (o.check_mirror_ambiguity && !mirror_excluded) {
      const Scalar sigma_pos_m = std::sqrt(unc->covariance.trace());
      const Scalar distinct_m = std::fmax(Scalar(3) * sigma_pos_m, Scalar(10) * o.step_tolerance);
      if ((mirror - best.x).norm() * scale > distinct_m) {
        const LmOutcome<3> alt = RunLm<3>(p, mirror, o.max_iterations, tolerance);
        const bool distinct = (alt.x - best.x).norm() * scale > distinct_m;
        if (alt.converged && distinct) {
          if (alt.cost + o.mirror_chi2_margin < best.cost) {
            best = alt;  // the first descent stopped in the worse of two minima
            unc = UncertaintyAt<3>(p, best.x, o.max_condition_number);
            if (!unc.ok()) return unc.status();
          } else if (alt.cost < best.cost + o.mirror_chi2_margin) {
            return Status(StatusCode::kDegenerate,
                          "multilateration: mirror ambiguity, anchors too close to one plane to tell "
                          "which side the tag is on (add anchor height diversity or use 2D)");
          }
        }
      }
    }
  }

  MultilaterationSolution sol;
  sol.position = Lift<D>(best.x, p.fixed_z) * scale + p.frame.centroid;
  if constexpr (D == 2) sol.position(2) = o.fixed_height;
  sol.covariance = unc->covariance;
  sol.dop = unc->dop;
  Scalar sum_sq = 0;
  const Vector3 pos = Lift<D>(best.x, p.fixed_z);
  for (size_t i = 0; i < p.count(); ++i) {
    const Scalar r = (pos - p.Anchor(i)).norm() - p.Range(i);
    sum_sq += r * r;
  }
  sol.rms_residual_m = std::sqrt(sum_sq / static_cast<Scalar>(p.count())) * scale;
  sol.iterations = best.iterations;
  return sol;
}

Status ValidateInput(const MultilaterationInput& in, const MultilaterationOptions& o) {
  if (in.anchor_positions == nullptr || in.ranges_m == nullptr) {
    return Status(StatusCode::kInvalidArgument, "multilateration: null anchor or range array");
  }
  if (in.sigmas_m == nullptr && !(in.default_sigma_m > 0 && std::isfinite(in.default_sigma_m))) {
    return Status(StatusCode::kInvalidArgument, "multilateration: default sigma must be > 0");
  }
  for (size_t i = 0; i < in.count; ++i) {
    if (!std::isfinite(in.ranges_m[i]) || in.ranges_m[i] < 0) {
      return Status(StatusCode::kInvalidArgument, "multilateration: range negative or not finite");
    }
    if (in.sigmas_m != nullptr && !(in.sigmas_m[i] > 0 && std::isfinite(in.sigmas_m[i]))) {
      return Status(StatusCode::kInvalidArgument, "multilateration: sigma must be finite and > 0");
    }
  }
  if (o.max_iterations < 1 || !(o.step_tolerance > 0) || !(o.max_condition_number > 1) ||
      !std::isfinite(o.mirror_chi2_margin) || !(o.min_anchor_spread_ratio >= 0)) {
    return Status(StatusCode::kInvalidArgument, "multilateration: bad solver options");
  }
  if (o.fixed_height_mode && !std::isfinite(o.fixed_height)) {
    return Status(StatusCode::kInvalidArgument, "multilateration: fixed height not finite");
  }
  if (o.has_height_range && !(std::isfinite(o.z_min_m) && std::isfinite(o.z_max_m) && o.z_min_m <= o.z_max_m &&
                               o.height_side_margin_m >= 0)) {
    return Status(StatusCode::kInvalidArgument, "multilateration: bad height range");
  }
  if (o.has_initial_guess && !o.initial_guess.allFinite()) {
    return Status(StatusCode::kInvalidArgument, "multilateration: initial guess not finite");
  }
  return Status::Ok();
}

}  // namespace

Result<MultilaterationSolution> Multilaterate(const MultilaterationInput& input,
                                               const MultilaterationOptions& options) {
  const Status valid = ValidateInput(input, options);
  if (!valid.ok()) return valid;
  const Result<AnchorFrame> frame =
      AnalyzeAnchorGeometry(input.anchor_positions, input.count, options.fixed_height_mode,
                            options.min_anchor_spread_ratio, options.has_height_range && !options.fixed_height_mode);
  if (!frame.ok()) return frame.status();
  Problem p{&input, *frame, 0};
  if (options.fixed_height_mode) {
    p.fixed_z = (options.fixed_height - frame->centroid(2)) / frame->scale;
    return Solve<2>(p, options);
  }
  return Solve<3>(p, options);
}

}  // namespace uwb
