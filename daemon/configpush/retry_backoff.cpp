#include "daemon/configpush/retry_backoff.h"

#include <algorithm>

namespace uwb {

int64_t RetryBackoff::Jittered(int64_t d) {
  // xorshift64*: cheap, deterministic per seed.
  rng_ ^= rng_ >> 12;
  rng_ ^= rng_ << 25;
  rng_ ^= rng_ >> 27;
  const uint64_t r = rng_ * 0x2545F4914F6CDD1Dull;
  const double u = double(r >> 11) * (1.0 / 9007199254740992.0);  // [0, 1)
  return static_cast<int64_t>(double(d) * (1.0 + options_.jitter * (2.0 * u - 1.0)));
}

void RetryBackoff::Start(int64_t now_ns) {
  active_ = true;
  attempts_ = 1;
  delay_ns_ = options_.first_ns;
  next_ns_ = now_ns + Jittered(delay_ns_);
}

void RetryBackoff::Retried(int64_t now_ns) {
  if (!active_) return;
  ++attempts_;
  delay_ns_ = std::min(options_.max_ns, delay_ns_ * 2);
  next_ns_ = now_ns + Jittered(delay_ns_);
}

}  // namespace uwb
