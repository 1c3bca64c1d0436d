#include "daemon/http/log_rate_limiter.h"

namespace uwb {

LogRateLimiter::Decision LogRateLimiter::Admit(Clock::time_point now) {
  std::lock_guard lock(mu_);
  if (!started_ || now - window_start_ >= window_) {
    started_ = true;
    window_start_ = now;
    in_window_ = 0;
  }
  Decision d;
  if (in_window_ < per_window_) {
    ++in_window_;
    d.log = true;
    d.dropped_before = dropped_;
    dropped_ = 0;
    return d;
  }
  d.announce = in_window_ == per_window_;  // the first one over the limit in this window
  ++in_window_;
  ++dropped_;
  return d;
}

}  // namespace uwb
