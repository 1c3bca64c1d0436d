#include "daemon/configpush/retry_backoff.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(RetryBackoff, DoublesWithJitterUpToCap) {
  RetryBackoff b({}, 42);
  EXPECT_FALSE(b.active());
  b.Start(0);
  EXPECT_TRUE(b.active());
  EXPECT_GE(b.next_ns(), 400'000'000);
  EXPECT_LE(b.next_ns(), 600'000'000);
  EXPECT_FALSE(b.due(b.next_ns() - 1));
  EXPECT_TRUE(b.due(b.next_ns()));
  int64_t expected = 500'000'000;
  bool saw_jitter = false;
  for (int i = 0; i < 12; ++i) {
    const int64_t now = b.next_ns();
    b.Retried(now);
    expected = std::min<int64_t>(expected * 2, 30'000'000'000);
    const int64_t d = b.next_ns() - now;
    EXPECT_GE(d, int64_t(expected * 0.8) - 1);
    EXPECT_LE(d, int64_t(expected * 1.2) + 1);
    saw_jitter |= d != expected;
  }
  EXPECT_TRUE(saw_jitter);
  EXPECT_EQ(b.current_delay_ns(), 30'000'000'000);
  EXPECT_EQ(b.attempts(), 13u);
  b.Stop();
  EXPECT_FALSE(b.due(INT64_MAX));
}

}  // namespace
}  // namespace uwb
