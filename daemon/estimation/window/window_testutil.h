// Test-only: synthetic epochs (every anchor ranged at the same time, as one RangeReport) for the
// window estimator's tests: per-anchor constant bias, Gaussian noise, gross outliers both ways,
// long NLOS bias on chosen anchors, silences; and the per-epoch least-squares baseline
// (Multilaterate on each epoch's ranges) on the same data. Seeded std::mt19937; deterministic.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "core/estimation/anchor_table.h"
#include "core/estimation/filter_settings.h"
#include "core/estimation/tag_tracker.h"

namespace uwb::testing {

struct EpochScenario {
  uint32_t seed = 1;
  double duration_s = 30;
  double rate_hz = 10;
  std::vector<Eigen::Vector3d> anchors;
  // Truth position at time t (seconds).
  std::function<Eigen::Vector3d(double)> truth;
  double noise_sigma_m = 0.05;
  double bias_min_m = 0, bias_max_m = 0;  // per-anchor constant bias, uniform in [min, max]
  double outlier_prob = 0;                // gross outliers, +-[outlier_min_m, outlier_max_m], sign random
  double outlier_min_m = 0.5, outlier_max_m = 3.0;
  std::vector<double> extra_bias_m;       // per anchor, added (e.g. one NLOS anchor reading long)
  // Anchors silent (bit i) in [silent_from_s, silent_to_s).
  uint32_t silent_mask = 0;
  double silent_from_s = 0, silent_to_s = 0;
};

struct Epoch {
  int64_t t_ns = 0;
  Eigen::Vector3d truth;
  std::vector<RangeObservation> ranges;
};

std::vector<Epoch> GenerateEpochs(const EpochScenario& s);

// Anchors on a rectangle's perimeter (8 or fewer), z alternating between z_lo and z_hi.
std::vector<Eigen::Vector3d> RingAnchors(int count, double width, double depth, double z_lo, double z_hi);

struct ErrorStats {
  size_t count = 0;
  double rmse_m = 0;   // horizontal (2-D) error in fixed-height mode, else 3-D
  double p95_m = 0;
  double max_m = 0;
  double mean_nees = 0;
};
struct ErrorAccumulator {
  std::vector<double> errors;
  double nees_sum = 0;
  size_t nees_count = 0;
  void Add(double error_m) { errors.push_back(error_m); }
  ErrorStats Stats() const;
};

// Per-epoch least squares (Multilaterate, its own start) on each epoch's ranges; epochs where it
// fails are skipped. Errors of epochs at or after `eval_after_s`.
ErrorStats LeastSquaresBaseline(const std::vector<Epoch>& epochs, const AnchorTable& table,
                                const FilterSettings& settings, double eval_after_s);

}  // namespace uwb::testing
