// Synthetic inter-anchor ranges for the calibration tests and bench/calibration_bench.cpp.
//
// Per pair that can hear each other (mean rx power at least min_rx_dbm) and per round, one DS-TWR range:
//   r = |p_i - p_j| + (d_i + d_j) / 2 * kMetresPerDeviceTick + PowerRangeBiasM(P) + n + nlos
// with P = tx_power_dbm - path_loss_1m_db - 10 * exponent * log10(distance) + fading (Gaussian, dB),
// n ~ N(0, noise_m^2) (noise_m drawn per pair uniformly in [noise_min_m, noise_max_m]) and nlos the
// bias of the pairs listed in nlos_pairs. The reported rx_dbm is P plus diag_noise_db of Gaussian
// noise (what a DW3000's diagnostics give). The channel constants default to the simulator's
// ChannelParams (firmware/sim/propagation.h). Deterministic for a seed. Not thread-safe (plain
// function over its own generator).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include "daemon/calibration/calibration_types.h"

namespace uwb::calibration {

struct SynthBoard {
  BoardId id = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // true antenna position
  double delay_error_ticks = 0;                           // true combined delay error d
};

struct SynthOptions {
  uint64_t seed = 1;
  int rounds = 20;
  double noise_min_m = 0.03;
  double noise_max_m = 0.03;
  bool power_bias = true;
  bool report_power = true;  // false: rx_dbm NaN
  double tx_power_dbm = -14.3;
  double path_loss_1m_db = 48.7;
  double path_loss_exponent = 2.0;
  double fading_db = 1.0;
  double diag_noise_db = 0.5;
  double min_rx_dbm = -90.0;
  std::vector<std::pair<BoardId, BoardId>> nlos_pairs;
  double nlos_bias_m = 0.7;
};

std::vector<RangeSample> SynthesizeRanges(const std::vector<SynthBoard>& boards, const SynthOptions& options);

// Mean rx power of a link of `distance_m` under `options`, dBm.
double SynthRxDbm(double distance_m, const SynthOptions& options);

}  // namespace uwb::calibration
