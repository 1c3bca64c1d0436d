// CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, input and output not reflected,
// final XOR 0. Check value: "123456789" -> 0x29B1. Used by the provisioning console's frame check
// (firmware/app/provisioning.h, docs/protocol.md) on the board and in `uwbctl provision`.
// Pure function, no heap, thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>

namespace uwb {

uint16_t Crc16CcittFalse(const uint8_t* bytes, size_t len);

}  // namespace uwb
