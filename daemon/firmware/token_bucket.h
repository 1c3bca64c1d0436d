// TokenBucket: a byte budget that refills at `rate` bytes/s up to `capacity` bytes, over an explicit
// monotonic time in ns (no clock of its own, so tests drive it). Values only; not thread-safe.
#pragma once

#include <algorithm>
#include <cstdint>

namespace uwb {

class TokenBucket {
 public:
  TokenBucket() = default;
  // Starts full.
  TokenBucket(double rate_bytes_per_s, double capacity_bytes, int64_t now_ns)
      : rate_(rate_bytes_per_s), capacity_(capacity_bytes), tokens_(capacity_bytes), last_ns_(now_ns) {}

  void Refill(int64_t now_ns) {
    if (now_ns > last_ns_) {
      tokens_ = std::min(capacity_, tokens_ + rate_ * double(now_ns - last_ns_) * 1e-9);
      last_ns_ = now_ns;
    }
  }
  bool CanTake(double bytes) const { return tokens_ >= bytes; }
  void Take(double bytes) { tokens_ -= bytes; }
  // When (ns, >= now) `bytes` will be available, given no other takes.
  int64_t ReadyAt(double bytes, int64_t now_ns) const {
    if (tokens_ >= bytes || rate_ <= 0) return now_ns;
    return now_ns + int64_t((bytes - tokens_) / rate_ * 1e9) + 1;
  }
  double tokens() const { return tokens_; }

 private:
  double rate_ = 0;
  double capacity_ = 0;
  double tokens_ = 0;
  int64_t last_ns_ = 0;
};

}  // namespace uwb
