// Short-address allocation: the UWB short address the gateway assigns a board at approval.
// 0 is "none" and 0xFFFF is the broadcast address, so addresses are 1..0xFFFE; the lowest free one
// is taken. Pure function; thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

namespace uwb {

// The lowest address in [1, 0xFFFE] not in `used` (any order, duplicates allowed), or none.
std::optional<uint16_t> LowestFreeShortAddress(std::span<const uint16_t> used);

}  // namespace uwb
