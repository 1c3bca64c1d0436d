#include "core/tdoa/tdoa_multilateration.h"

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

// Normalised problem: q = (p - centroid) / scale, rho' = (rho - mean rho) / scale, b' likewise.
// Sigma-normalised residuals (and the cost) are the same as in metres.
struct Problem {
  const TdoaInput* in;
  AnchorFrame frame;
  Scalar rho_mean = 0;  // metres
  Scalar fixed_z = 0;   // normalised fixed height (2D)
  bool robust = false;
  Scalar huber_k = 0;

  size_t count() const { return in->count; }
  Vector3 Anchor(size_t i) const { return (in->anchor_positions[i] - frame.centroid) / frame.scale; }
  Scalar Rho(size_t i) const { return (in->arrivals_m[i] - rho_mean) / frame.scale; }
  Scalar SigmaM(size_t i) const { return in->sigmas_m ? in->sigmas_m[i] : in->default_sigma_m; }
  Scalar Sigma(size_t i) const { return SigmaM(i) / frame.scale; }
  // Huber weight of a sigma-normalised residual (1 when not robust).
  Scalar Weight(Scalar r) const {
    const Scalar a = std::fabs(r);
    return robust && a > huber_k ? huber_k / a : Scalar(1);
  }
  Scalar Loss(Scalar r) const {
    const Scalar a = std::fabs(r);
    return robust && a > huber_k ? Scalar(2) * huber_k * a - huber_k * huber_k : r * r;
  }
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

constexpr Scalar kMinDistance = Scalar(1e-6);

// State: D position coordinates then b (normalised).
template <int D>
using State = Eigen::Matrix<Scalar, D + 1, 1>;
template <int D>
using StateMat = Eigen::Matrix<Scalar, D + 1, D + 1>;

template <int D>
Scalar Residual(const Problem& p, const State<D>& v, size_t i, Vector3* diff_out = nullptr) {
  const Vector3 diff = Lift<D>(v.template head<D>(), p.fixed_z) - p.Anchor(i);
  if (diff_out) *diff_out = diff;
  return (diff.norm() + v(D) - p.Rho(i)) / p.Sigma(i);
}

template <int D>
Scalar Cost(const Problem& p, const State<D>& v) {
  Scalar c = 0;
  for (size_t i = 0; i < p.count(); ++i) c += p.Loss(Residual<D>(p, v, i));
  return c;
}

template <int D>
struct Linearisation {
  StateMat<D> h = StateMat<D>::Zero();
  State<D> g = State<D>::Zero();
  Scalar cost = 0;
};

template <int D>
Linearisation<D> Linearise(const Problem& p, const State<D>& v) {
  Linearisation<D> lin;
  for (size_t i = 0; i < p.count(); ++i) {
    Vector3 diff;
    const Scalar r = Residual<D>(p, v, i, &diff);
    const Scalar s = p.Sigma(i);
    const Scalar w = p.Weight(r);
    lin.cost += p.Loss(r);
    const Scalar d = diff.norm();
    State<D> j;
    if (d > kMinDistance) {
      j.template head<D>() = diff.template head<D>() / (d * s);
    } else {
      j.template head<D>().setZero();
    }
    j(D) = Scalar(1) / s;
    lin.h += w * j * j.transpose();
    lin.g += w * j * r;
  }
  return lin;
}

template <int D>
struct LmOutcome {
  State<D> v = State<D>::Zero();
  Scalar cost = 0;
  int iterations = 0;
  bool converged = false;
};

template <int D>
LmOutcome<D> RunLm(const Problem& p, const State<D>& start, int max_iterations, Scalar tolerance) {
  LmOutcome<D> out;
  out.v = start;
  Linearisation<D> lin = Linearise<D>(p, out.v);
  Scalar lambda = Scalar(1e-3);
  for (int it = 1; it <= max_iterations; ++it) {
    out.iterations = it;
    StateMat<D> a = lin.h;
    for (int k = 0; k <= D; ++k) a(k, k) += lambda * (lin.h(k, k) + Scalar(1e-6));
    const State<D> step = a.ldlt().solve(-lin.g);
    if (!step.allFinite()) break;
    const Scalar step_norm = step.norm();
    const State<D> candidate = out.v + step;
    if (Cost<D>(p, candidate) < lin.cost) {
      out.v = candidate;
      lin = Linearise<D>(p, out.v);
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

// Closed form in D horizontal-or-full coordinates: per arrival
//   2 q_i . x - 2 rho_i b + w = |q_i|^2 + dz_i^2 - rho_i^2,   w = b^2 - |x|^2 (- z^2 when coplanar),
// least squares in (x, b, w). dz_i: the fixed height's offset (2D) or 0 (3D, or coplanar: see caller).
// Returns false when the system is singular or the answer far outside the layout.
template <int D>
bool LinearStart(const Problem& p, bool include_dz, Vec<D>* x, Scalar* b, Scalar* w) {
  using Row = Eigen::Matrix<Scalar, D + 2, 1>;
  Eigen::Matrix<Scalar, D + 2, D + 2> m = Eigen::Matrix<Scalar, D + 2, D + 2>::Zero();
  Row rhs = Row::Zero();
  for (size_t i = 0; i < p.count(); ++i) {
    const Vector3 q3 = p.Anchor(i);
    const Vec<D> q = q3.template head<D>();
    const Scalar rho = p.Rho(i);
    Row row;
    row.template head<D>() = Scalar(2) * q;
    row(D) = Scalar(-2) * rho;
    row(D + 1) = 1;
    Scalar y = q.squaredNorm() - rho * rho;
    if (include_dz) {
      const Scalar dz = p.fixed_z - q3(2);
      y += dz * dz;
    }
    m += row * row.transpose();
    rhs += row * y;
  }
  const Eigen::LDLT<Eigen::Matrix<Scalar, D + 2, D + 2>> ldlt(m);
  if (ldlt.info() != Eigen::Success) return false;
  const Row sol = ldlt.solve(rhs);
  if (!sol.allFinite() || sol.template head<D>().norm() > Scalar(10)) return false;
  *x = sol.template head<D>();
  *b = sol(D);
  *w = sol(D + 1);
  return true;
}

// Which side of the anchors' plane the height range puts the tag on (3D): -1 below, +1 above, 0 none.
int HeightSide(const Problem& p, const TdoaOptions& o) {
  if (!o.has_height_range || std::abs(p.frame.plane_normal.z()) < Scalar(0.9)) return 0;
  const Scalar plane_z = p.frame.centroid.z();
  if (o.z_max_m < plane_z - o.height_side_margin_m) return -1;
  if (o.z_min_m > plane_z + o.height_side_margin_m) return 1;
  return 0;
}

bool InHeightRange(const TdoaOptions& o, Scalar z_m) {
  return z_m >= o.z_min_m - o.height_side_margin_m && z_m <= o.z_max_m + o.height_side_margin_m;
}

// b for a given position: the mean of rho_i - |x - q_i| (normalised).
template <int D>
Scalar EmissionFor(const Problem& p, const Vec<D>& x) {
  Scalar sum = 0;
  for (size_t i = 0; i < p.count(); ++i) sum += p.Rho(i) - (Lift<D>(x, p.fixed_z) - p.Anchor(i)).norm();
  return sum / static_cast<Scalar>(p.count());
}

template <int D>
State<D> StartPoint(const Problem& p, const TdoaOptions& o, int side) {
  State<D> v = State<D>::Zero();
  Vec<D> x = Vec<D>::Zero();
  if (o.has_initial_guess) {
    x = ((o.initial_guess - p.frame.centroid) / p.frame.scale).template head<D>();
  } else if (D == 3 && p.frame.coplanar && side != 0) {
    Vec<2> xy;
    Scalar b = 0, w = 0;
    if (LinearStart<2>(p, false, &xy, &b, &w)) {
      const Scalar z2 = b * b - xy.squaredNorm() - w;
      const Scalar h = std::sqrt(std::fmax(z2, Scalar(0.25)));
      x.template head<2>() = xy;
      x(D - 1) = Scalar(side) * h;
    } else {
      x(D - 1) = Scalar(side);
    }
  } else {
    Scalar b = 0, w = 0;
    if (!LinearStart<D>(p, D == 2, &x, &b, &w)) {
      x = Vec<D>::Zero();
      if constexpr (D == 3) x(2) = Scalar(side > 0 ? 1 : -1);
    }
  }
  v.template head<D>() = x;
  v(D) = EmissionFor<D>(p, x);
  return v;
}

struct Uncertainty {
  Matrix3 covariance = Matrix3::Zero();
  DilutionOfPrecision dop;
  Scalar emission_var_m2 = 0;
};

// Information of (position, b) in metres: A = sum w u u^T / s^2, c = sum w u / s^2, d = sum w / s^2;
// the position's is the Schur complement A - c c^T / d.
template <int D>
struct Information {
  Mat<D> a = Mat<D>::Zero();
  Vec<D> c = Vec<D>::Zero();
  Scalar d = 0;
  Mat<D> Position() const { return a - c * c.transpose() / d; }
};

template <int D>
Result<Uncertainty> UncertaintyAt(const Problem& p, const State<D>& v, Scalar max_condition) {
  Information<D> info, unit;
  const Vector3 pos = Lift<D>(v.template head<D>(), p.fixed_z);
  for (size_t i = 0; i < p.count(); ++i) {
    const Vector3 diff = pos - p.Anchor(i);
    const Scalar dist = diff.norm();
    if (dist <= kMinDistance) continue;
    const Vec<D> u = diff.template head<D>() / dist;
    const Scalar s = p.SigmaM(i);
    const Scalar w = p.Weight(Residual<D>(p, v, i)) / (s * s);
    info.a += w * u * u.transpose();
    info.c += w * u;
    info.d += w;
    unit.a += u * u.transpose();
    unit.c += u;
    unit.d += 1;
  }
  if (!(info.d > 0)) return Status(StatusCode::kDegenerate, "tdoa: no usable arrival");
  const Result<Mat<D>> cov = InvertInformation(info.Position(), max_condition);
  if (!cov.ok()) return cov.status();
  const Result<Mat<D>> unit_cov = InvertInformation(unit.Position(), max_condition);
  if (!unit_cov.ok()) return unit_cov.status();
  Uncertainty u;
  u.covariance.template topLeftCorner<D, D>() = *cov;
  u.dop = DopFromCovariance(*unit_cov);
  // var(b) = (d - c^T A^-1 c)^-1 = 1/d + c^T cov c / d^2 (block inverse through the Schur complement).
  u.emission_var_m2 = Scalar(1) / info.d + info.c.dot(*cov * info.c) / (info.d * info.d);
  const Scalar unit_var_b = Scalar(1) / unit.d + unit.c.dot(*unit_cov * unit.c) / (unit.d * unit.d);
  u.dop.gdop = std::sqrt(u.dop.pdop * u.dop.pdop + unit_var_b);
  return u;
}

template <int D>
Result<TdoaSolution> Solve(const Problem& p, const TdoaOptions& o) {
  const Scalar scale = p.frame.scale;
  const Scalar tolerance = o.step_tolerance / scale;
  const size_t needed = o.has_initial_guess ? D + 1 : D + 2;
  if (p.count() < needed) {
    return Status(StatusCode::kDegenerate, D == 3 ? "tdoa: too few arrivals (3D needs >= 5, or >= 4 with a guess)"
                                                  : "tdoa: too few arrivals (2D needs >= 4, or >= 3 with a guess)");
  }
  const int side = D == 3 ? HeightSide(p, o) : 0;
  if (D == 3 && p.frame.coplanar && side == 0) {
    return Status(StatusCode::kDegenerate,
                  "tdoa: anchors coplanar, z has a mirror ambiguity (use 2D fixed height, or give a height "
                  "range on one side of the anchors)");
  }
  LmOutcome<D> best = RunLm<D>(p, StartPoint<D>(p, o, side), o.max_iterations, tolerance);
  if constexpr (D == 3) {
    const auto height_m = [&](const State<3>& v) { return v(2) * scale + p.frame.centroid.z(); };
    const auto usable = [&](const LmOutcome<3>& r) { return r.converged && InHeightRange(o, height_m(r.v)); };
    if (side != 0 && best.converged && !InHeightRange(o, height_m(best.v))) {
      const Vector3 n = p.frame.plane_normal;
      State<3> mirror = best.v;
      mirror.template head<3>() = best.v.template head<3>() - Scalar(2) * n.dot(best.v.template head<3>()) * n;
      const LmOutcome<3> alt = RunLm<3>(p, mirror, o.max_iterations, tolerance);
      if (usable(alt)) best = alt;
    }
    // With few arrivals the closed form can land in a far minimum; with a height range, retry from
    // the 2D closed form at the middle of the range and keep the better usable answer.
    if (o.has_height_range && !o.has_initial_guess && !usable(best)) {
      Problem flat = p;
      flat.fixed_z = ((o.z_min_m + o.z_max_m) / Scalar(2) - p.frame.centroid.z()) / scale;
      Vec<2> xy;
      Scalar b = 0, w = 0;
      if (LinearStart<2>(flat, true, &xy, &b, &w)) {
        State<3> v;
        v.template head<2>() = xy;
        v(2) = flat.fixed_z;
        v(3) = EmissionFor<3>(p, v.template head<3>());
        const LmOutcome<3> alt = RunLm<3>(p, v, o.max_iterations, tolerance);
        if (usable(alt) || (!best.converged && alt.converged)) best = alt;
      }
    }
  }
  // Few arrivals and a tag near one anchor can send the descent from the closed form down a
  // hyperbola's asymptote (no convergence) or into a poor minimum. Then retry from the anchor that
  // heard the blink first (the tag is most likely nearest to it), pulled a tenth towards the centroid,
  // and from the centroid; keep the converged answer of least cost (in the height range, if any).
  const Scalar dof = static_cast<Scalar>(p.count()) - Scalar(D + 1);
  const auto acceptable = [&](const LmOutcome<D>& r) {
    if (!r.converged) return false;
    if constexpr (D == 3) {
      if (o.has_height_range && !InHeightRange(o, r.v(2) * scale + p.frame.centroid.z())) return false;
    }
    return true;
  };
  if (!o.has_initial_guess && (!acceptable(best) || best.cost > Scalar(3) * dof + Scalar(9))) {
    size_t first = 0;
    for (size_t i = 1; i < p.count(); ++i)
      if (p.Rho(i) < p.Rho(first)) first = i;
    Vec<D> starts[2];
    starts[0] = Scalar(0.9) * p.Anchor(first).template head<D>();
    starts[1] = Vec<D>::Zero();
    if constexpr (D == 3) {
      const Scalar z_start = o.has_height_range
                                 ? ((o.z_min_m + o.z_max_m) / Scalar(2) - p.frame.centroid.z()) / scale
                                 : Scalar(side > 0 ? 1 : -1);
      if (o.has_height_range || p.frame.coplanar) starts[0](2) = starts[1](2) = z_start;
    }
    for (const Vec<D>& x : starts) {
      State<D> v;
      v.template head<D>() = x;
      v(D) = EmissionFor<D>(p, x);
      const LmOutcome<D> alt = RunLm<D>(p, v, o.max_iterations, tolerance);
      if (acceptable(alt) && (!acceptable(best) || alt.cost < best.cost)) best = alt;
      else if (!best.converged && alt.converged) best = alt;
    }
  }
  if (!best.converged) return Status(StatusCode::kNotConverged, "tdoa: iteration limit reached");
  const Result<Uncertainty> unc = UncertaintyAt<D>(p, best.v, o.max_condition_number);
  if (!unc.ok()) return unc.status();

  TdoaSolution sol;
  sol.position = Lift<D>(best.v.template head<D>(), p.fixed_z) * scale + p.frame.centroid;
  if constexpr (D == 2) sol.position(2) = o.fixed_height;
  sol.covariance = unc->covariance;
  sol.dop = unc->dop;
  sol.emission_m = best.v(D) * scale + p.rho_mean;
  sol.emission_sigma_m = std::sqrt(unc->emission_var_m2);
  Scalar sum_sq = 0;
  for (size_t i = 0; i < p.count(); ++i) {
    const Scalar r = Residual<D>(p, best.v, i);
    if (p.robust && std::fabs(r) > p.huber_k) ++sol.downweighted;
    const Scalar rm = r * p.SigmaM(i);
    sum_sq += rm * rm;
  }
  sol.rms_residual_m = std::sqrt(sum_sq / static_cast<Scalar>(p.count()));
  sol.iterations = best.iterations;
  return sol;
}

Status ValidateInput(const TdoaInput& in, const TdoaOptions& o) {
  if (in.anchor_positions == nullptr || in.arrivals_m == nullptr) {
    return Status(StatusCode::kInvalidArgument, "tdoa: null anchor or arrival array");
  }
  if (in.sigmas_m == nullptr && !(in.default_sigma_m > 0 && std::isfinite(in.default_sigma_m))) {
    return Status(StatusCode::kInvalidArgument, "tdoa: default sigma must be finite and > 0");
  }
  for (size_t i = 0; i < in.count; ++i) {
    if (!std::isfinite(in.arrivals_m[i]) || std::fabs(in.arrivals_m[i]) > Scalar(1e4)) {
      return Status(StatusCode::kInvalidArgument, "tdoa: arrival not finite or beyond 1e4 m of the origin");
    }
    if (in.sigmas_m != nullptr && !(in.sigmas_m[i] > 0 && std::isfinite(in.sigmas_m[i]))) {
      return Status(StatusCode::kInvalidArgument, "tdoa: sigma must be finite and > 0");
    }
  }
  if (o.max_iterations < 1 || !(o.step_tolerance > 0) || !(o.max_condition_number > 1) ||
      !(o.min_anchor_spread_ratio >= 0) || (o.robust && !(o.huber_k > 0 && std::isfinite(o.huber_k)))) {
    return Status(StatusCode::kInvalidArgument, "tdoa: bad solver options");
  }
  if (o.fixed_height_mode && !std::isfinite(o.fixed_height)) {
    return Status(StatusCode::kInvalidArgument, "tdoa: fixed height not finite");
  }
  if (o.has_height_range && !(std::isfinite(o.z_min_m) && std::isfinite(o.z_max_m) && o.z_min_m <= o.z_max_m &&
                               o.height_side_margin_m >= 0)) {
    return Status(StatusCode::kInvalidArgument, "tdoa: bad height range");
  }
  if (o.has_initial_guess && !o.initial_guess.allFinite()) {
    return Status(StatusCode::kInvalidArgument, "tdoa: initial guess not finite");
  }
  return Status::Ok();
}

}  // namespace

Result<TdoaSolution> SolveTdoa(const TdoaInput& input, const TdoaOptions& options) {
  const Status valid = ValidateInput(input, options);
  if (!valid.ok()) return valid;
  const Result<AnchorFrame> frame =
      AnalyzeAnchorGeometry(input.anchor_positions, input.count, options.fixed_height_mode,
                            options.min_anchor_spread_ratio, options.has_height_range && !options.fixed_height_mode);
  if (!frame.ok()) return frame.status();
  Problem p{&input, *frame, 0, 0, options.robust, options.huber_k};
  Scalar sum = 0;
  for (size_t i = 0; i < input.count; ++i) sum += input.arrivals_m[i];
  p.rho_mean = sum / static_cast<Scalar>(input.count);
  if (options.fixed_height_mode) {
    p.fixed_z = (options.fixed_height - frame->centroid(2)) / frame->scale;
    return Solve<2>(p, options);
  }
  return Solve<3>(p, options);
}

Result<DilutionOfPrecision> ComputeTdoaDop(const Vector3* anchor_positions, size_t count, const Vector3& position,
                                           bool fixed_height_mode) {
  if (anchor_positions == nullptr) return Status(StatusCode::kInvalidArgument, "tdoa dop: null anchor array");
  if (!position.allFinite()) return Status(StatusCode::kInvalidArgument, "tdoa dop: position not finite");
  const size_t needed = fixed_height_mode ? 3 : 4;
  if (count < needed) return Status(StatusCode::kDegenerate, "tdoa dop: too few anchors");
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double d = 0;
  for (size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d diff = (position - anchor_positions[i]).cast<double>();
    const double dist = diff.norm();
    if (dist < 1e-3) continue;
    Eigen::Vector3d u = diff / dist;
    if (fixed_height_mode) u(2) = 0;  // z is known: only the horizontal part informs
    a += u * u.transpose();
    c += u;
    d += 1;
  }
  if (d < static_cast<double>(needed)) return Status(StatusCode::kDegenerate, "tdoa dop: too few anchors");
  const Eigen::Matrix3d schur = a - c * c.transpose() / d;
  if (fixed_height_mode) {
    const Matrix2 info = schur.topLeftCorner<2, 2>().cast<Scalar>();
    const Result<Matrix2> cov = InvertInformation(info, Scalar(1e8));
    if (!cov.ok()) return cov.status();
    DilutionOfPrecision dop = DopFromCovariance(*cov);
    dop.gdop = static_cast<Scalar>(std::sqrt(double(dop.pdop) * dop.pdop + 1.0 / d + c.head<2>().dot(cov->cast<double>() * c.head<2>()) / (d * d)));
    return dop;
  }
  const Matrix3 info = schur.cast<Scalar>();
  const Result<Matrix3> cov = InvertInformation(info, Scalar(1e8));
  if (!cov.ok()) return cov.status();
  DilutionOfPrecision dop = DopFromCovariance(*cov);
  dop.gdop = static_cast<Scalar>(std::sqrt(double(dop.pdop) * dop.pdop + 1.0 / d + c.dot(cov->cast<double>() * c) / (d * d)));
  return dop;
}

}  // namespace uwb
