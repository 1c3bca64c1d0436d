// Cross-check of a tag's own estimate (PositionReport) against the gateway's server estimate.
//
// Discrepancy: d = p_server - p_tag at the same time (metres, site frame); normalised
//   m = sqrt(d^T (P_server + P_tag)^-1 d)
// (a Mahalanobis distance with the sum of the two covariances; independent errors assumed). In
// fixed-height mode one of the covariances has no z information: when the summed z variance is
// below 1e-9 m^2 the test uses x and y only.
//
// CrossCheck: the per-tag state machine agree / diverged since T / no data, with hysteresis: it goes
// to kDiverged after `enter_count` consecutive comparisons above `diverge_above`, back to kAgree
// after `exit_count` consecutive ones below `agree_below`, and to kNoData when no comparison was
// possible for `no_data_after_ns`. Each call returns whether the state changed (an event).
// Time: caller's nanoseconds (the gateway's realtime clock). Thread-safety: none; plain values.
#pragma once

#include <cstdint>

#include "core/common/scalar.h"
#include "daemon/hub/position_update.h"

namespace uwb {

struct Discrepancy {
  bool valid = false;      // false when the summed covariance is not positive definite
  double metres = 0;       // |d|
  double normalised = 0;   // Mahalanobis distance, dimensionless
  int dimensions = 0;      // 3, or 2 when z is not compared
};

Discrepancy ComputeDiscrepancy(const Vector3& p_server, const Matrix3& cov_server, const Vector3& p_tag,
                               const Matrix3& cov_tag);

struct CrossCheckOptions {
  // sqrt of the 99.9 % chi-square quantile with 3 dof is 4.03; 2 dof: 3.72.
  double diverge_above = 4.0;
  double agree_below = 3.0;
  int enter_count = 3;
  int exit_count = 3;
  int64_t no_data_after_ns = 2'000'000'000;
};

class CrossCheck {
 public:
  explicit CrossCheck(CrossCheckOptions options = {}) : options_(options) {}

  // One comparison at `t_ns`. Returns true if the state changed.
  bool OnComparison(double normalised, int64_t t_ns);
  // Periodic tick: falls back to kNoData when the last comparison is too old. True on a change.
  bool OnTick(int64_t t_ns);

  CrossCheckState state() const { return state_; }
  // When the current kDiverged period started (time of the first comparison above the gate).
  int64_t diverged_since_ns() const { return diverged_since_ns_; }
  int64_t last_comparison_ns() const { return last_ns_; }

 private:
  CrossCheckOptions options_;
  CrossCheckState state_ = CrossCheckState::kNoData;
  int above_ = 0;
  int below_ = 0;
  int64_t first_above_ns_ = 0;
  int64_t diverged_since_ns_ = 0;
  int64_t last_ns_ = 0;
  bool have_last_ = false;
};

}  // namespace uwb
