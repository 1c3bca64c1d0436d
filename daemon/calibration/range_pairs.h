// Range pairs: validating the raw inter-anchor samples of a calibration run and pooling them per pair.
//
// Each sample is checked (finite, non-negative, below max_range_m, rounds > 0, two distinct boards);
// a bad one is rejected with a reason that names the sample index and both boards, never dropped
// silently. The accepted samples of a pair (both directions pooled) are corrected for the
// power-dependent range bias:  r_corr = r - PowerRangeBiasM(rx_dbm)  (core/ranging/range_bias.h),
// then samples further than max(outlier_mads x 1.4826 x MAD, outlier_floor_m) from the pair's median
// are dropped as glitches (counted per pair), and the rest averaged with weight `rounds`.
//
// sigma of a pair mean (metres): sqrt(s^2 / n_rounds + model_sigma_m^2), where s is the sample standard
// deviation when the pair has at least min_samples_for_spread samples and default_range_sigma_m
// otherwise; model_sigma_m covers what averaging does not remove (bias-table error, survey error when
// the caller adds it).
//
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "daemon/calibration/calibration_types.h"

namespace uwb::calibration {

struct PairOptions {
  double max_range_m = 300.0;
  double outlier_mads = 5.0;
  double outlier_floor_m = 0.15;
  int min_samples_for_spread = 5;
  double default_range_sigma_m = 0.05;  // one range, when the pair has too few samples to say
  double model_sigma_m = 0.005;
  bool correct_power_bias = true;
};

// The pooled measurement of one unordered pair (a < b).
struct PairMeasurement {
  BoardId a = 0;
  BoardId b = 0;
  double range_m = 0;         // mean of the accepted samples, power-bias corrected, metres
  double sigma_m = 0;         // standard deviation of range_m (see the top of this file)
  double spread_m = 0;        // sample standard deviation of one range (0 with one sample)
  double power_bias_m = 0;    // mean power bias that was subtracted
  int samples = 0;            // accepted samples
  uint64_t rounds = 0;        // sum of their rounds
  int glitches = 0;           // samples dropped as far from the pair's median
  int without_power = 0;      // samples with no rx power (not corrected)
};

struct RejectedSample {
  size_t index = 0;  // position in the input
  BoardId a = 0;
  BoardId b = 0;
  std::string reason;  // e.g. "sample 12 (board 0x..2 - board 0x..5): range is NaN"
};

struct PairSet {
  std::vector<PairMeasurement> pairs;  // sorted by (a, b)
  std::vector<RejectedSample> rejected;
};

PairSet PoolPairs(const std::vector<RangeSample>& samples, const PairOptions& options = {});

}  // namespace uwb::calibration
