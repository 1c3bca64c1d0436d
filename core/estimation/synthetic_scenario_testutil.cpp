#include "core/estimation/synthetic_scenario_testutil.h"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

namespace uwb::testing {

std::vector<Eigen::Vector3d> PaperAnchors() {
  return {{0.81, 3.63, 3.01}, {0.81, 6.38, 3.01}, {6.31, 7.66, 2.83}, {6.72, 3.65, 2.64}, {2.77, 0.07, 0.91}};
}

void FillTable(const std::vector<Eigen::Vector3d>& positions, AnchorTable* table) {
  uint32_t id = 2;
  for (const Eigen::Vector3d& p : positions) {
    const Result<uint16_t> added = table->Add(id++, p.cast<Scalar>());
    EXPECT_TRUE(added.ok()) << added.status().message();
  }
}

namespace {

Eigen::Vector3d WaypointPosition(const std::vector<Eigen::Vector3d>& w, double s) {
  double perimeter = 0;
  for (size_t i = 0; i < w.size(); ++i) perimeter += (w[(i + 1) % w.size()] - w[i]).norm();
  s = std::fmod(s, perimeter);
  for (size_t i = 0; i < w.size(); ++i) {
    const Eigen::Vector3d d = w[(i + 1) % w.size()] - w[i];
    const double len = d.norm();
    if (s <= len) return w[i] + d * (s / len);
    s -= len;
  }
  return w.front();
}

}  // namespace

std::vector<SyntheticRange> GenerateScenario(const ScenarioConfig& c, const std::vector<Eigen::Vector3d>& anchors) {
  std::mt19937 rng(c.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * uni(rng); };

  std::vector<SyntheticRange> out;
  const size_t n_slots = static_cast<size_t>(c.duration_s / c.slot_s);
  out.reserve(n_slots);
  Eigen::Vector3d p = c.start_position;
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  if (c.motion == Motion::kWhiteNoiseAccel) {
    for (int i = 0; i < 3; ++i) v[i] = c.start_velocity_sigma_mps * gauss(rng);
    if (c.planar) v.z() = 0;
  }
  const double q = c.accel_sigma_mps2 * c.accel_sigma_mps2;
  const double dt = c.slot_s;
  // Cholesky factor of the per-axis CV process noise over one slot.
  const double l11 = std::sqrt(q * dt * dt * dt / 3);
  const double l21 = (q * dt * dt / 2) / l11;
  const double l22 = std::sqrt(q * dt - l21 * l21);

  for (size_t k = 0; k < n_slots; ++k) {
    const double t = static_cast<double>(k) * dt;
    if (k > 0) {
      if (c.motion == Motion::kWhiteNoiseAccel) {
        for (int i = 0; i < 3; ++i) {
          if (c.planar && i == 2) continue;
          const double a = gauss(rng), b = gauss(rng);
          p[i] += v[i] * dt + l11 * a;
          v[i] += l21 * a + l22 * b;
        }
      } else if (c.motion == Motion::kWaypoints) {
        const Eigen::Vector3d next = WaypointPosition(c.waypoints, c.speed_mps * t);
        v = (next - p) / dt;
        p = next;
      }
    } else if (c.motion == Motion::kWaypoints) {
      p = WaypointPosition(c.waypoints, 0);
    }
    Eigen::Vector3d truth = p;
    if (c.teleport_at_s >= 0 && t >= c.teleport_at_s) truth += c.teleport_offset;

    const size_t a = k % anchors.size();
    bool silent = false;
    for (const SilentWindow& w : c.silences) {
      if (t >= w.start_s && t < w.end_s && ((w.anchor_mask >> a) & 1u)) silent = true;
    }
    // Draw every random number even when silent, so silences do not change the rest of the log.
    const double noise = c.range_sigma_m * gauss(rng);
    const double u_out = uni(rng), u_nlos = uni(rng);
    const double outlier = uniform(c.outlier_min_m, c.outlier_max_m);
    const double nlos_bias = uniform(c.nlos_min_m, c.nlos_max_m);
    const double nlos_db = uniform(c.nlos_db_min, c.nlos_db_max);
    const double los_db = uniform(0.5, c.los_rx_fp_db_max);
    if (silent) continue;

    SyntheticRange r;
    r.truth_position = truth;
    r.truth_velocity = v;
    double range = (truth - anchors[a]).norm() + noise;
    double diag = los_db;
    if (u_out < c.outlier_prob) {
      r.outlier = true;
      range += outlier;
    } else if (u_nlos < c.nlos_prob) {
      r.nlos = true;
      range += nlos_bias;
      diag = nlos_db;
    }
    r.obs.t_ns = static_cast<int64_t>(std::llround(t * 1e9));
    r.obs.anchor_index = static_cast<uint16_t>(a);
    r.obs.range_m = static_cast<Scalar>(range);
    r.obs.rx_minus_fp_db = c.diagnostics ? static_cast<Scalar>(diag) : std::numeric_limits<Scalar>::quiet_NaN();
    out.push_back(r);
  }
  return out;
}

double PositionNees(const TrackState& s, const Eigen::Vector3d& truth, bool fixed_height) {
  const Eigen::Vector3d e = s.position.cast<double>() - truth;
  const Eigen::Matrix3d P = s.position_covariance.cast<double>();
  if (fixed_height) {
    const Eigen::Vector2d e2 = e.head<2>();
    return e2.dot(P.topLeftCorner<2, 2>().ldlt().solve(e2));
  }
  return e.dot(P.ldlt().solve(e));
}

RunStats RunScenario(TagTracker* tracker, const std::vector<SyntheticRange>& ranges, double eval_after_s,
                     double eval_until_s) {
  RunStats st;
  const bool fixed = tracker->settings().mode == FilterMode::kFixedHeight;
  double sum_e2 = 0, sum_h2 = 0, sum_nees = 0;
  size_t within = 0;
  for (const SyntheticRange& r : ranges) {
    const MeasurementStatus ms = tracker->Update(r.obs);
    const bool fused = ms.result == MeasurementResult::kFused;
    if (r.outlier) {
      ++st.outliers;
      st.outliers_fused += fused;
    }
    if (r.nlos) {
      ++st.nlos;
      st.nlos_fused += fused;
      st.nlos_rejected += ms.result == MeasurementResult::kRejectedNlos || ms.result == MeasurementResult::kRejectedGate;
      st.nlos_inflated += fused && ms.measurement_sigma_m > tracker->settings().range_sigma_m;
    }
    const double t = static_cast<double>(r.obs.t_ns) * 1e-9;
    if (st.first_fix_s < 0 && tracker->has_fix()) st.first_fix_s = t;
    if (t < eval_after_s || (eval_until_s >= 0 && t >= eval_until_s)) continue;
    if (!tracker->has_fix()) {
      ++st.epochs_without_fix;
      continue;
    }
    const TrackState s = tracker->state();
    if (!s.position.allFinite() || !s.position_covariance.allFinite()) {
      ++st.non_finite;
      continue;
    }
    const Eigen::Vector3d e = s.position.cast<double>() - r.truth_position;
    const double e2 = fixed ? e.head<2>().squaredNorm() : e.squaredNorm();
    sum_e2 += e2;
    sum_h2 += e.head<2>().squaredNorm();
    st.max_error_m = std::max(st.max_error_m, std::sqrt(e2));
    sum_nees += PositionNees(s, r.truth_position, fixed);
    bool ok = true;
    for (int i = 0; i < (fixed ? 2 : 3); ++i) {
      ok = ok && std::abs(e[i]) <= 3 * std::sqrt(static_cast<double>(s.position_covariance(i, i)));
    }
    within += ok;
    ++st.epochs;
  }
  if (st.epochs > 0) {
    const double n = static_cast<double>(st.epochs);
    st.rms_error_m = std::sqrt(sum_e2 / n);
    st.rms_horizontal_m = std::sqrt(sum_h2 / n);
    st.mean_nees = sum_nees / n;
    st.frac_within_3sigma = static_cast<double>(within) / n;
  }
  return st;
}

void ChiSquareMeanBounds95(int dof, int n, double* lo, double* hi) {
  const double k = static_cast<double>(dof) * n;
  const double z = 1.959964;
  const double a = 2.0 / (9.0 * k);
  *lo = k * std::pow(1 - a - z * std::sqrt(a), 3) / n;
  *hi = k * std::pow(1 - a + z * std::sqrt(a), 3) / n;
}

}  // namespace uwb::testing
