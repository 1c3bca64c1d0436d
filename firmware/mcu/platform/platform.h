// The bare-metal platform of the MCU images (firmware/mcu/platform): what the images may ask of it
// besides semihosting (semihost.h). Single execution context, no allocation.
#pragma once

#include <cstddef>
#include <cstdint>

namespace uwb::mcu {

// Bytes of the stack region ever written since reset (the reset handler paints it), and its size.
size_t StackUsedBytes();
size_t StackSizeBytes();

// SysTick as a free-running down-counter of processor clock ticks (24 bits, polled, no interrupt).
void CycleCounterStart();
uint32_t CycleCounterRead();
// Ticks from `earlier` to `later` readings (the counter counts down and wraps at 2^24).
inline uint32_t TicksBetween(uint32_t earlier, uint32_t later) { return (earlier - later) & 0xFFFFFFu; }
// A loop of exactly 2 * iterations instructions (subs, bne): calibrates ticks against instructions.
void RunInstructionLoop(uint32_t iterations);

}  // namespace uwb::mcu
