#include "daemon/http/log_rate_limiter.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(LogRateLimiter, AtMostNPerWindowThenOneNoticeAndTheCountAfter) {
  LogRateLimiter limiter(3, std::chrono::seconds(10));
  const auto t0 = LogRateLimiter::Clock::now();
  for (int i = 0; i < 3; ++i) {
    const auto d = limiter.Admit(t0 + std::chrono::milliseconds(i));
    EXPECT_TRUE(d.log);
    EXPECT_FALSE(d.announce);
  }
  const auto over = limiter.Admit(t0 + std::chrono::seconds(1));
  EXPECT_FALSE(over.log);
  EXPECT_TRUE(over.announce);  // the first one over the limit: say that more are suppressed
  for (int i = 0; i < 100; ++i) {
    const auto d = limiter.Admit(t0 + std::chrono::seconds(2));
    EXPECT_FALSE(d.log);
    EXPECT_FALSE(d.announce);
  }
  const auto next = limiter.Admit(t0 + std::chrono::seconds(10));  // a new window
  EXPECT_TRUE(next.log);
  EXPECT_EQ(next.dropped_before, 101u);
  EXPECT_EQ(limiter.Admit(t0 + std::chrono::seconds(11)).dropped_before, 0u);
}

}  // namespace
}  // namespace uwb
