#include "core/estimation/acquisition.h"

#include <algorithm>
#include <cmath>

namespace uwb {
namespace {

struct Sample {
  std::array<Vector3, kMaxAnchors> positions;
  std::array<Scalar, kMaxAnchors> ranges;
  std::array<Scalar, kMaxAnchors> sigmas;
  std::array<int64_t, kMaxAnchors> times;
  size_t count = 0;
};

Result<MultilaterationSolution> Solve(const Sample& s, const FilterSettings& settings, const SiteBounds* bounds) {
  MultilaterationInput in;
  in.anchor_positions = s.positions.data();
  in.ranges_m = s.ranges.data();
  in.sigmas_m = s.sigmas.data();
  in.count = s.count;
  in.default_sigma_m = settings.range_sigma_m;
  MultilaterationOptions opt;
  opt.fixed_height_mode = settings.mode == FilterMode::kFixedHeight;
  opt.fixed_height = settings.fixed_height_m;
  if (bounds != nullptr && bounds->has_height && bounds->Validate().ok()) {
    opt.has_height_range = true;
    opt.z_min_m = bounds->z_min_m;
    opt.z_max_m = bounds->z_max_m;
  }
  return Multilaterate(in, opt);
}

Scalar TimeSpan(const Sample& s) {
  const auto [lo, hi] = std::minmax_element(s.times.begin(), s.times.begin() + s.count);
  return static_cast<Scalar>(static_cast<double>(*hi - *lo) * 1e-9);
}

}  // namespace

Result<Acquisition> Acquire(const AcquisitionBuffer& buffer, const AnchorTable& anchors, int64_t t_ns,
                            const FilterSettings& settings, const SiteBounds* bounds) {
  const size_t min_anchors = settings.mode == FilterMode::kFixedHeight ? 3 : 4;
  const int64_t window_ns = static_cast<int64_t>(static_cast<double>(settings.init_window_s) * 1e9);
  Sample s;
  for (uint16_t i = 0; i < anchors.size(); ++i) {
    const AcquisitionBuffer::Entry& e = buffer.at(i);
    if (!e.valid || e.t_ns > t_ns || t_ns - e.t_ns > window_ns) continue;
    s.positions[s.count] = anchors.at(i).position;
    s.ranges[s.count] = e.range_m;
    s.sigmas[s.count] = e.sigma_m;
    s.times[s.count] = e.t_ns;
    ++s.count;
  }
  if (s.count < min_anchors) {
    return Status(StatusCode::kUnavailable, "too few anchors heard within init_window_s");
  }
  for (int attempt = 0; attempt < 2; ++attempt) {
    Result<MultilaterationSolution> sol = Solve(s, settings, bounds);
    if (sol.ok() && std::isfinite(sol->rms_residual_m) && sol->position.allFinite() &&
        sol->rms_residual_m <= settings.init_max_rms_m) {
      Acquisition a;
      a.solution = sol.value();
      a.anchors_used = s.count;
      a.time_span_s = TimeSpan(s);
      return a;
    }
    if (!sol.ok() && sol.status().code() == StatusCode::kDegenerate) return sol.status();
    if (attempt == 1 || s.count <= min_anchors || !sol.ok()) {
      return sol.ok() ? Status(StatusCode::kOutOfRange, "initial fix RMS residual above init_max_rms_m")
                      : sol.status();
    }
    // Drop the anchor with the largest normalised residual and try once more.
    size_t worst = 0;
    Scalar worst_r = -1;
    for (size_t k = 0; k < s.count; ++k) {
      const Scalar r = std::abs((sol->position - s.positions[k]).norm() - s.ranges[k]) / s.sigmas[k];
      if (r > worst_r) {
        worst_r = r;
        worst = k;
      }
    }
    const size_t last = s.count - 1;
    s.positions[worst] = s.positions[last];
    s.ranges[worst] = s.ranges[last];
    s.sigmas[worst] = s.sigmas[last];
    s.times[worst] = s.times[last];
    --s.count;
  }
  return Status(StatusCode::kOutOfRange, "initial fix RMS residual above init_max_rms_m");
}

}  // namespace uwb
