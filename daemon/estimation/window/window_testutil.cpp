#include "daemon/estimation/window/window_testutil.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/geometry/multilateration.h"

namespace uwb::testing {

std::vector<Epoch> GenerateEpochs(const EpochScenario& s) {
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> noise(0, s.noise_sigma_m);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<double> bias(s.anchors.size());
  for (double& b : bias) b = s.bias_min_m + (s.bias_max_m - s.bias_min_m) * u01(rng);
  std::vector<Epoch> out;
  const int n = int(s.duration_s * s.rate_hz);
  for (int k = 0; k < n; ++k) {
    const double t = 1.0 + double(k) / s.rate_hz;
    Epoch e;
    e.t_ns = int64_t(std::llround(t * 1e9));
    e.truth = s.truth(t - 1.0);
    for (size_t a = 0; a < s.anchors.size(); ++a) {
      const bool silent = ((s.silent_mask >> a) & 1u) != 0 && t - 1.0 >= s.silent_from_s && t - 1.0 < s.silent_to_s;
      // Draw every random number whatever happens, so scenarios differing only in silences match.
      const double nz = noise(rng);
      const double out_u = u01(rng), out_sign = u01(rng), out_mag = u01(rng);
      if (silent) continue;
      double r = (s.anchors[a] - e.truth).norm() + bias[a] + nz;
      if (a < s.extra_bias_m.size()) r += s.extra_bias_m[a];
      if (out_u < s.outlier_prob) {
        const double m = s.outlier_min_m + (s.outlier_max_m - s.outlier_min_m) * out_mag;
        r += out_sign < 0.5 ? -m : m;
      }
      RangeObservation o;
      o.t_ns = e.t_ns;
      o.anchor_index = uint16_t(a);
      o.range_m = Scalar(std::max(r, -0.4));
      e.ranges.push_back(o);
    }
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<Eigen::Vector3d> RingAnchors(int count, double width, double depth, double z_lo, double z_hi) {
  const Eigen::Vector2d pts[8] = {{0, 0},         {width / 2, -0.3}, {width, 0},       {width + 0.3, depth / 2},
                                  {width, depth}, {width / 2, depth + 0.3}, {0, depth}, {-0.3, depth / 2}};
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2d p = pts[(i * 8 / count) % 8];
    out.emplace_back(p.x(), p.y(), i % 2 == 0 ? z_lo : z_hi);
  }
  return out;
}

ErrorStats ErrorAccumulator::Stats() const {
  ErrorStats s;
  s.count = errors.size();
  if (errors.empty()) return s;
  double sum2 = 0;
  for (double e : errors) sum2 += e * e;
  s.rmse_m = std::sqrt(sum2 / double(errors.size()));
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  s.p95_m = sorted[std::min(sorted.size() - 1, size_t(0.95 * double(sorted.size())))];
  s.max_m = sorted.back();
  s.mean_nees = nees_count ? nees_sum / double(nees_count) : 0;
  return s;
}

ErrorStats LeastSquaresBaseline(const std::vector<Epoch>& epochs, const AnchorTable& table,
                                const FilterSettings& settings, double eval_after_s) {
  ErrorAccumulator acc;
  const bool fixed = settings.mode == FilterMode::kFixedHeight;
  for (const Epoch& e : epochs) {
    if (double(e.t_ns) * 1e-9 - 1.0 < eval_after_s) continue;
    std::vector<Vector3> pos;
    std::vector<Scalar> ranges;
    for (const RangeObservation& o : e.ranges) {
      pos.push_back(table.at(o.anchor_index).position);
      ranges.push_back(o.range_m);
    }
    MultilaterationInput in;
    in.anchor_positions = pos.data();
    in.ranges_m = ranges.data();
    in.count = pos.size();
    in.default_sigma_m = settings.range_sigma_m;
    MultilaterationOptions opt;
    opt.fixed_height_mode = fixed;
    opt.fixed_height = settings.fixed_height_m;
    const Result<MultilaterationSolution> sol = Multilaterate(in, opt);
    if (!sol.ok()) continue;
    Eigen::Vector3d d = sol->position.cast<double>() - e.truth;
    if (fixed) d.z() = 0;
    acc.Add(d.norm());
  }
  return acc.Stats();
}

}  // namespace uwb::testing
