// GateState: the innovation gate's memory, in the style of an outlier filter state struct.
//
// The gate itself is the normalised test ratio  innovation^2 / (gate_sigma^2 * innovation_variance):
// a measurement passes when the ratio is <= 1. A gate alone can lock a filter out for good (once the
// estimate is wrong every true range looks like an outlier), so GateState remembers the current run of
// consecutive gate rejections; when that run has lasted gate_recovery_s and holds at least
// kMinRejectionsForRecovery measurements, RecoveryDue() says the track should be re-acquired.
// Times in the tracker's ns time base. Plain value; not thread-safe.
#pragma once

#include <cstdint>

#include "core/common/scalar.h"

namespace uwb {

inline constexpr uint32_t kMinRejectionsForRecovery = 3;

// innovation^2 / (gate_sigma^2 * innovation_variance). REQUIRES: innovation_variance > 0.
inline Scalar GateTestRatio(Scalar innovation, Scalar innovation_variance, Scalar gate_sigma) {
  return innovation * innovation / (gate_sigma * gate_sigma * innovation_variance);
}

struct GateState {
  int64_t last_fused_t_ns = 0;        // time of the last fused measurement (or of the fix)
  int64_t rejection_run_start_t_ns = 0;
  uint32_t rejection_run_count = 0;   // consecutive gate rejections since the last fusion

  // A fresh fix at t_ns counts as a fusion.
  void Start(int64_t t_ns) {
    last_fused_t_ns = t_ns;
    rejection_run_count = 0;
  }
  void OnFused(int64_t t_ns) { Start(t_ns); }
  void OnRejected(int64_t t_ns) {
    if (rejection_run_count == 0) rejection_run_start_t_ns = t_ns;
    ++rejection_run_count;
  }
  bool RecoveryArmed() const { return rejection_run_count >= kMinRejectionsForRecovery; }
  bool RecoveryDue(int64_t t_ns, Scalar gate_recovery_s) const {
    return RecoveryArmed() &&
           static_cast<double>(t_ns - rejection_run_start_t_ns) * 1e-9 >= static_cast<double>(gate_recovery_s);
  }
};

}  // namespace uwb
