// GateState: the innovation gate's memory, in the style of an outlier filter state struct.
//
// The gate itself is the normalised test ratio  innovation^2 / (gate_sigma^2 * innovation_variance):
// a measurement passes when the ratio is <= 1. A gate alone can lock a filter out for good (once the
// estimate is wrong every true range looks like an outlier), and a wrong estimate whose covariance
// has grown while coasting may let the odd range through and settle on a false solution that keeps
// rejecting most anchors. So GateState counts gate decisions over consecutive windows of
// gate_recovery_s: when a window ends holding at least kMinRejectionsForRecovery rejections and more
// rejections than fusions, RecoveryDue() says the track should be re-acquired.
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
  int64_t last_fused_t_ns = 0;     // time of the last fused measurement (or of the fix)
  int64_t window_start_t_ns = 0;   // start of the current counting window
  uint32_t window_fused = 0;
  uint32_t window_rejected = 0;

  // A fresh fix at t_ns counts as a fusion and opens a new window.
  void Start(int64_t t_ns) {
    last_fused_t_ns = t_ns;
    window_start_t_ns = t_ns;
    window_fused = 0;
    window_rejected = 0;
  }
  void OnFused(int64_t t_ns) {
    last_fused_t_ns = t_ns;
    ++window_fused;
  }
  void OnRejected(int64_t /*t_ns*/) { ++window_rejected; }
  // Most measurements of the current window rejected.
  bool RecoveryArmed() const {
    return window_rejected >= kMinRejectionsForRecovery && window_rejected > window_fused;
  }
  // Call after each gate decision. When the window (gate_recovery_s long) has ended, returns whether
  // it calls for recovery and opens the next window.
  bool RecoveryDue(int64_t t_ns, Scalar gate_recovery_s) {
    if (static_cast<double>(t_ns - window_start_t_ns) * 1e-9 < static_cast<double>(gate_recovery_s)) {
      return false;
    }
    const bool due = RecoveryArmed();
    window_start_t_ns = t_ns;
    window_fused = 0;
    window_rejected = 0;
    return due;
  }
};

}  // namespace uwb
