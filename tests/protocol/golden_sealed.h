// The sealed golden datagrams: fixed key seeds, device id and counter, so a board implementation
// can check its key derivation, nonce and sealing byte for byte. Test-only code.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/protocol/frame_header.h"

namespace uwb::golden {

using Entries = std::vector<std::pair<std::string, std::string>>;

// Every intermediate value (hex) of sealing `payload` in `direction` with the fixed inputs of
// golden_messages.h: seeds, public keys, session keys, header, nonce, payload and datagram.
// Entries come in a fixed order. Empty on a libsodium failure.
Entries MakeSealedVector(Direction direction, const std::vector<uint8_t>& payload);

// File name of the vector: "sealed_uplink.txt" / "sealed_downlink.txt".
std::string SealedVectorFile(Direction direction);

}  // namespace uwb::golden
