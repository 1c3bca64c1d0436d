#include "daemon/ingest/rate_limiter.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

SourceKey Key(uint32_t n) {
  SourceKey k{};
  k[10] = 0xff;
  k[11] = 0xff;
  k[12] = uint8_t(n >> 24);
  k[13] = uint8_t(n >> 16);
  k[14] = uint8_t(n >> 8);
  k[15] = uint8_t(n);
  return k;
}

TEST(SourceRateLimiter, BurstThenSustainedRate) {
  SourceRateLimiter rl({.rate_per_s = 100, .burst = 10, .capacity = 8});
  int allowed = 0;
  for (int i = 0; i < 50; ++i) allowed += rl.Allow(Key(1), 0);
  EXPECT_EQ(allowed, 10);
  // One second later: 100 more tokens, capped at the burst of 10.
  allowed = 0;
  for (int i = 0; i < 50; ++i) allowed += rl.Allow(Key(1), 1'000'000'000);
  EXPECT_EQ(allowed, 10);
  // 10 ms later: exactly one token.
  allowed = 0;
  for (int i = 0; i < 5; ++i) allowed += rl.Allow(Key(1), 1'010'000'000);
  EXPECT_EQ(allowed, 1);
}

TEST(SourceRateLimiter, FloodFromOneSourceDoesNotStarveAnother) {
  SourceRateLimiter rl({.rate_per_s = 1000, .burst = 20, .capacity = 16});
  int64_t t = 0;
  int other_allowed = 0, flood_allowed = 0;
  for (int ms = 0; ms < 1000; ++ms) {
    t = int64_t(ms) * 1'000'000;
    for (int i = 0; i < 100; ++i) flood_allowed += rl.Allow(Key(1), t);  // 100 000/s
    other_allowed += rl.Allow(Key(2), t);                                 // 1 000/s
  }
  EXPECT_EQ(other_allowed, 1000);
  EXPECT_LE(flood_allowed, 1000 + 20 + 1);
  EXPECT_GE(flood_allowed, 990);
}

TEST(SourceRateLimiter, BoundedTableEvictsLeastRecentlySeen) {
  SourceRateLimiter rl({.rate_per_s = 1, .burst = 2, .capacity = 4});
  for (uint32_t s = 1; s <= 4; ++s) EXPECT_TRUE(rl.Allow(Key(s), 0));
  EXPECT_TRUE(rl.Allow(Key(1), 0));   // key 1 now most recent, 0 tokens left
  EXPECT_FALSE(rl.Allow(Key(1), 0));
  for (uint32_t s = 100; s < 1100; ++s) {  // a thousand spoofed sources
    rl.Allow(Key(s), 0);
    EXPECT_LE(rl.size(), 4u);
    rl.Allow(Key(1), 0);  // key 1 stays recent, so it is never evicted: its bucket stays empty
  }
  EXPECT_FALSE(rl.Allow(Key(1), 0));  // not reset to a full bucket by eviction
  EXPECT_GT(rl.evictions(), 900u);
  // Every entry still reachable after all the backward-shift deletions.
  // (each has one token left; a lost entry would come back with a full bucket of two)
  for (uint32_t s = 1097; s < 1100; ++s) {
    EXPECT_TRUE(rl.Allow(Key(s), 0)) << s;
    EXPECT_FALSE(rl.Allow(Key(s), 0)) << s;
  }
}

}  // namespace
}  // namespace uwb
