// LogRateLimiter: at most `per_window` log lines per fixed window (e.g. 10 per 10 s) for one kind of
// message that clients can trigger at will (bad requests), so that a flood of them cannot flood
// the log. The first message over the limit in a window is told to announce the suppression; the
// first message of a later window learns how many were dropped in between.
// Thread-safety: Admit() may be called from any thread (one mutex).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <mutex>

namespace uwb {

class LogRateLimiter {
 public:
  using Clock = std::chrono::steady_clock;
  LogRateLimiter(size_t per_window, Clock::duration window) : per_window_(per_window), window_(window) {}

  struct Decision {
    bool log = false;              // write this message
    bool announce = false;         // not this message, but write "further ones are suppressed"
    uint64_t dropped_before = 0;   // with `log`: messages dropped since the last one written
  };
  Decision Admit(Clock::time_point now);

 private:
  std::mutex mu_;
  const size_t per_window_;
  const Clock::duration window_;
  Clock::time_point window_start_{};
  bool started_ = false;
  size_t in_window_ = 0;
  uint64_t dropped_ = 0;
};

}  // namespace uwb
