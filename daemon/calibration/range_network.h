// Range network adjustment: the one estimator under both calibration solvers.
//
// Model of a pooled pair measurement (range_pairs.h) between boards a and b:
//   r_ab = |p_a - p_b| + (d_a + d_b) / 2 * kMetresPerDeviceTick + e,   e ~ N(0, sigma_ab^2)
// p: antenna positions (site frame, m); d: each board's combined antenna-delay error in ticks (TX + RX,
// true minus configured; see antenna_delay_solver.h). Any subset of the coordinates and delays is
// free; the rest are held at their given values. The antenna-delay solver frees delays (and the
// positions of boards it suspects moved); the self-survey frees positions.
//
// Solver: Gauss-Newton with iteratively re-weighted least squares on z = residual / sigma: Huber
// (k = huber_k) until converged, then Tukey's biweight (c = tukey_c) from there, which gives a pair
// with |z| > c weight 0 ("rejected"). A step that raises the robust cost is halved (up to 20 times).
// If the Tukey weights leave some parameter with no accepted pair, the Huber optimum is kept
// (tukey_fell_back).
// Covariance of the free parameters: (J^T W J)^-1 with W = robust weight / sigma^2, times
// max(1, chi2 / dof) (chi2 = sum of w z^2, dof = effective pairs - free parameters).
//
// Observability: the normal matrix is equilibrated (unit diagonal) and must have its smallest
// eigenvalue above rank_tolerance; otherwise kDegenerate naming the boards that carry the
// unobservable direction. A free parameter no pair touches is kDegenerate too.
//
// Thread-safety: pure function.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "core/common/status.h"
#include "daemon/calibration/calibration_types.h"
#include "daemon/calibration/range_pairs.h"

namespace uwb::calibration {

struct NetworkBoard {
  BoardId id = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // start value (free) or the fixed value
  std::array<bool, 3> position_free{false, false, false};
  double delay_ticks = 0;  // combined delay error d, ticks
  bool delay_free = false;
};

struct NetworkPair {
  int a = 0;  // indices into the board list
  int b = 0;
  double range_m = 0;
  double sigma_m = 0;  // > 0
};

enum class RobustLoss { kNone, kHuber, kHuberThenTukey };

struct NetworkOptions {
  RobustLoss loss = RobustLoss::kHuberThenTukey;
  double huber_k = 1.5;
  double tukey_c = 4.685;
  int max_iterations = 100;
  double step_tolerance_m = 1e-8;  // converged when no parameter moves more (delays: in metres)
  double rank_tolerance = 1e-9;
};

struct NetworkSolution {
  std::vector<NetworkBoard> boards;      // solved values
  // Index of each board's free delay / coordinate in `covariance`, -1 when fixed.
  std::vector<int> delay_index;
  std::vector<std::array<int, 3>> position_index;
  Eigen::MatrixXd covariance;            // free parameters: ticks^2, m^2, ticks*m
  std::vector<double> residual_m;        // per pair: measured - model
  std::vector<double> weight;            // per pair: final robust weight in [0, 1]
  double chi2 = 0;
  int dof = 0;
  double scale = 1;                      // the max(1, chi2 / dof) applied to the covariance
  int iterations = 0;
  bool converged = false;
  // The Tukey phase would have left a parameter without any accepted pair: the Huber optimum (every
  // pair kept, outliers down-weighted) is returned instead.
  bool tukey_fell_back = false;
};

Result<NetworkSolution> AdjustNetwork(const std::vector<NetworkBoard>& boards,
                                      const std::vector<NetworkPair>& pairs,
                                      const NetworkOptions& options = {});

}  // namespace uwb::calibration
