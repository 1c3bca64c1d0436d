#include "daemon/devices/short_address.h"

#include <gtest/gtest.h>

#include <vector>

namespace uwb {
namespace {

TEST(ShortAddress, LowestFreeSkipsZeroAndUsed) {
  EXPECT_EQ(LowestFreeShortAddress({}), 1);
  std::vector<uint16_t> used{1, 2, 4, 2};
  EXPECT_EQ(LowestFreeShortAddress(used), 3);
  used.push_back(3);
  EXPECT_EQ(LowestFreeShortAddress(used), 5);
}

TEST(ShortAddress, FullSpaceHasNone) {
  std::vector<uint16_t> all;
  for (uint32_t a = 1; a <= 0xFFFE; ++a) all.push_back(uint16_t(a));
  EXPECT_FALSE(LowestFreeShortAddress(all).has_value());
  all.pop_back();
  EXPECT_EQ(LowestFreeShortAddress(all), 0xFFFE);
}

}  // namespace
}  // namespace uwb
