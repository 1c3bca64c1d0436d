#include "firmware/sim/sim_clock.h"

namespace uwb::sim {

void SimClock::SetTimer(int64_t deadline_ns) {
  CancelTimer();
  const int64_t t_ps = (deadline_ns - boot_offset_ns_) * kPsPerNs;
  pending_ = queue_.Schedule(t_ps, [this] {
    pending_ = 0;
    if (sink_ != nullptr) sink_->OnTimer();
  });
}

void SimClock::CancelTimer() {
  if (pending_ != 0) queue_.Cancel(pending_);
  pending_ = 0;
}

}  // namespace uwb::sim
