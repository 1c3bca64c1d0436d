// Test geometries for the calibration solver tests.
#pragma once

#include <Eigen/Core>
#include <random>
#include <vector>

#include "daemon/calibration/calibration_synth.h"

namespace uwb::calibration::testing {

// n boards (ids 101..) spread over a size_x x size_y room, heights in [z_lo, z_hi], at least
// `min_sep` m apart; delay errors uniform in +-spread ticks.
inline std::vector<SynthBoard> RandomBoards(int n, uint64_t seed, double spread_ticks = 30.0, double size_x = 20.0,
                                            double size_y = 15.0, double z_lo = 0.5, double z_hi = 3.0,
                                            double min_sep = 1.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<SynthBoard> out;
  while (int(out.size()) < n) {
    const Eigen::Vector3d p(u(rng) * size_x, u(rng) * size_y, z_lo + (z_hi - z_lo) * u(rng));
    bool ok = true;
    for (const SynthBoard& b : out) ok = ok && (b.position_m - p).norm() >= min_sep;
    if (!ok) continue;
    out.push_back({BoardId(101 + out.size()), p, (2 * u(rng) - 1) * spread_ticks});
  }
  return out;
}

// Exact data: no noise, no fading, exact power readings (the bias is still in the ranges).
inline SynthOptions ExactSynth(uint64_t seed) {
  SynthOptions o;
  o.seed = seed;
  o.rounds = 6;  // >= min_samples_for_spread: the pair sigma is the model floor, not the 5 cm default
  o.noise_min_m = o.noise_max_m = 0;
  o.fading_db = 0;
  o.diag_noise_db = 0;
  o.min_rx_dbm = -200;
  return o;
}

}  // namespace uwb::calibration::testing
