// RetryBackoff: the ConfigPush retransmission schedule of docs/protocol.md: first retry after
// 500 ms, then doubling up to 30 s, each delay with +/-20 % jitter, forever until reset.
// Time: caller's monotonic nanoseconds. Thread-safety: none; plain value.
#pragma once

#include <cstdint>

namespace uwb {

struct BackoffOptions {
  int64_t first_ns = 500'000'000;
  int64_t max_ns = 30'000'000'000;
  double jitter = 0.2;  // +/- fraction of each delay
};

class RetryBackoff {
 public:
  explicit RetryBackoff(BackoffOptions options = {}, uint64_t seed = 1) : options_(options), rng_(seed | 1) {}

  // A new transmission at `now_ns` (first try or a newer revision): the next retry is after ~first.
  void Start(int64_t now_ns);
  // The retry due at next_ns() went out at `now_ns`; the delay doubles.
  void Retried(int64_t now_ns);
  void Stop() { active_ = false; }

  bool active() const { return active_; }
  bool due(int64_t now_ns) const { return active_ && now_ns >= next_ns_; }
  int64_t next_ns() const { return next_ns_; }
  uint32_t attempts() const { return attempts_; }
  int64_t current_delay_ns() const { return delay_ns_; }

 private:
  int64_t Jittered(int64_t d);
  BackoffOptions options_;
  uint64_t rng_;
  bool active_ = false;
  int64_t delay_ns_ = 0;
  int64_t next_ns_ = 0;
  uint32_t attempts_ = 0;
};

}  // namespace uwb
