#include "daemon/devices/short_address.h"

#include <bitset>
#include <memory>

namespace uwb {

std::optional<uint16_t> LowestFreeShortAddress(std::span<const uint16_t> used) {
  auto taken = std::make_unique<std::bitset<65536>>();
  for (uint16_t a : used) taken->set(a);
  for (uint32_t a = 1; a <= 0xFFFE; ++a) {
    if (!taken->test(a)) return static_cast<uint16_t>(a);
  }
  return std::nullopt;
}

}  // namespace uwb
