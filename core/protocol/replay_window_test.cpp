#include "core/protocol/replay_window.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <set>

namespace uwb {
namespace {

using V = ReplayWindow::Verdict;
constexpr uint64_t kW = ReplayWindow::kWindowSize;

// Check + Accept as a receiver does after authentication.
V Offer(ReplayWindow& w, uint64_t c) {
  V v = w.Check(c);
  if (v == V::kNew) w.Accept(c);
  return v;
}

TEST(ReplayWindow, EmptyAcceptsAnything) {
  for (uint64_t c : {uint64_t{0}, uint64_t{1}, UINT64_MAX}) {
    ReplayWindow w;
    EXPECT_TRUE(w.empty());
    EXPECT_EQ(Offer(w, c), V::kNew);
    EXPECT_EQ(w.highest(), c);
    EXPECT_EQ(Offer(w, c), V::kDuplicate);
  }
}

TEST(ReplayWindow, InOrderThenDuplicates) {
  ReplayWindow w;
  for (uint64_t c = 1; c <= 1000; ++c) ASSERT_EQ(Offer(w, c), V::kNew) << c;
  EXPECT_EQ(w.highest(), 1000u);
  for (uint64_t c = 1000 - kW + 1; c <= 1000; ++c) EXPECT_EQ(w.Check(c), V::kDuplicate) << c;
  EXPECT_EQ(w.Check(1000 - kW), V::kTooOld);
  EXPECT_EQ(w.Check(1), V::kTooOld);
  EXPECT_EQ(w.Check(1001), V::kNew);
}

TEST(ReplayWindow, ReorderWithinWindow) {
  ReplayWindow w;
  EXPECT_EQ(Offer(w, 500), V::kNew);
  // Every counter still inside the window is accepted once, in any order.
  EXPECT_EQ(Offer(w, 500 - kW + 1), V::kNew);  // oldest slot
  EXPECT_EQ(Offer(w, 499), V::kNew);
  EXPECT_EQ(Offer(w, 437), V::kNew);  // crosses the 64-bit word boundary
  EXPECT_EQ(Offer(w, 436), V::kNew);
  EXPECT_EQ(Offer(w, 499), V::kDuplicate);
  EXPECT_EQ(Offer(w, 437), V::kDuplicate);
  EXPECT_EQ(Offer(w, 500 - kW + 1), V::kDuplicate);
  EXPECT_EQ(Offer(w, 500 - kW), V::kTooOld);
  EXPECT_EQ(w.highest(), 500u);
}

TEST(ReplayWindow, AdvanceKeepsSeenBitsAcrossWords) {
  ReplayWindow k;
  EXPECT_EQ(Offer(k, 100), V::kNew);
  EXPECT_EQ(Offer(k, 90), V::kNew);
  EXPECT_EQ(Offer(k, 100 + 37), V::kNew);   // shift by 37
  EXPECT_EQ(Offer(k, 137 + 64), V::kNew);   // shift by a whole word
  EXPECT_EQ(k.Check(100), V::kDuplicate);   // offset 101
  EXPECT_EQ(k.Check(90), V::kDuplicate);    // offset 111
  EXPECT_EQ(k.Check(95), V::kNew);          // never seen
  EXPECT_EQ(k.Check(137), V::kDuplicate);
  EXPECT_EQ(Offer(k, 201 + 17), V::kNew);   // 90 is now offset 128 -> out
  EXPECT_EQ(k.Check(90), V::kTooOld);
  EXPECT_EQ(k.Check(100), V::kDuplicate);   // offset 118
}

TEST(ReplayWindow, HugeJumpForgetsOldAndRejectsThem) {
  ReplayWindow w;
  for (uint64_t c = 1; c <= 10; ++c) Offer(w, c);
  const uint64_t epoch = uint64_t{7} << 32;  // board rebooted into a new counter epoch
  EXPECT_EQ(Offer(w, epoch), V::kNew);
  EXPECT_EQ(w.Check(10), V::kTooOld);
  EXPECT_EQ(w.Check(epoch - 1), V::kNew);
  EXPECT_EQ(w.Check(epoch - kW + 1), V::kNew);
  EXPECT_EQ(w.Check(epoch - kW), V::kTooOld);
  EXPECT_EQ(Offer(w, UINT64_MAX), V::kNew);
  EXPECT_EQ(Offer(w, UINT64_MAX), V::kDuplicate);
  EXPECT_EQ(w.Check(epoch), V::kTooOld);
}

TEST(ReplayWindow, AcceptIgnoresNonNew) {
  ReplayWindow w;
  Offer(w, 1000);
  w.Accept(1);     // too old: no effect
  w.Accept(1000);  // duplicate: no effect
  EXPECT_EQ(w.highest(), 1000u);
  EXPECT_EQ(w.Check(999), V::kNew);
}

TEST(ReplayWindow, Reset) {
  ReplayWindow w;
  w.Accept(5000);
  EXPECT_FALSE(w.empty());
  EXPECT_EQ(w.Check(5000), V::kDuplicate);
  EXPECT_EQ(w.Check(1), V::kTooOld);
  w.Reset();
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(w.Check(1), V::kNew);
}

// Against a reference model (a set of everything seen) on random reordered/duplicated streams.
TEST(ReplayWindow, MatchesReferenceModel) {
  std::mt19937_64 rng(12345);
  for (int trial = 0; trial < 20; ++trial) {
    ReplayWindow w;
    std::set<uint64_t> seen;
    uint64_t highest = 0;
    uint64_t base = 1000 + rng() % 1000;
    for (int i = 0; i < 5000; ++i) {
      const int kind = static_cast<int>(rng() % 10);
      uint64_t c;
      if (kind < 6) c = base++;                                  // in order
      else if (kind < 9) c = base - 1 - rng() % (2 * kW);        // reordered / old / duplicate
      else c = base += rng() % 300;                              // jump
      V expected;
      if (seen.empty() || c > highest) expected = V::kNew;
      else if (highest - c >= kW) expected = V::kTooOld;
      else expected = seen.count(c) ? V::kDuplicate : V::kNew;
      ASSERT_EQ(Offer(w, c), expected) << "trial " << trial << " i " << i << " c " << c;
      if (expected == V::kNew) {
        seen.insert(c);
        if (c > highest) highest = c;
      }
    }
  }
}

}  // namespace
}  // namespace uwb
