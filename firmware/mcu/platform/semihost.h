// Semihosting (ARM "Angel" calls through BKPT 0xAB) for the qemu test images: console output and
// the exit status. Only for images run under a debugger or qemu -semihosting; on a board without a
// debugger attached the BKPT faults. Not thread-safe; no allocation.
#pragma once

#include <cstddef>
#include <cstdint>

namespace uwb::mcu {

// Writes a NUL-terminated string to the host's console.
void SemihostWrite(const char* text);
// Ends the program: qemu exits with status 0 when `ok`, else 1. Never returns.
[[noreturn]] void SemihostExit(bool ok);

}  // namespace uwb::mcu
