#include "firmware/mcu/platform/platform.h"

namespace uwb::mcu {
namespace {
// SysTick registers (ARMv7-M ARM B3.3.2): control/status, reload, current value.
volatile uint32_t* const kSystCsr = reinterpret_cast<volatile uint32_t*>(0xE000E010u);
volatile uint32_t* const kSystRvr = reinterpret_cast<volatile uint32_t*>(0xE000E014u);
volatile uint32_t* const kSystCvr = reinterpret_cast<volatile uint32_t*>(0xE000E018u);
constexpr uint32_t kEnable = 1u << 0, kProcessorClock = 1u << 2;
}  // namespace

void CycleCounterStart() {
  *kSystRvr = 0xFFFFFFu;
  *kSystCvr = 0;
  *kSystCsr = kEnable | kProcessorClock;  // no TICKINT: polled
}

uint32_t CycleCounterRead() { return *kSystCvr; }

void RunInstructionLoop(uint32_t iterations) {
  __asm__ volatile(
      "1: subs %0, %0, #1\n"
      "   bne 1b\n"
      : "+r"(iterations)
      :
      : "cc");
}

}  // namespace uwb::mcu
