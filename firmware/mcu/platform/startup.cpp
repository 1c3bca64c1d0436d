// Reset and the vector table of the MCU images (Cortex-M4F). The reset handler enables the FPU,
// copies .data/.tdata from flash, zeroes .tbss/.bss, points picolibc's TLS at its block, paints the
// stack (StackUsedBytes, platform.h), runs the static constructors and calls uwb_mcu_main(); its return
// value is the image's semihosting exit status. Every fault ends the run as a failure.
#include <cstddef>
#include <cstdint>

#include "firmware/mcu/platform/platform.h"
#include "firmware/mcu/platform/semihost.h"

extern "C" {
extern uint32_t __data_start[], __data_end[], __data_source[], __bss_start[], __bss_end[];
extern uint32_t __stack_bottom[], __stack_top[], __tls_base[];
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
void _set_tls(void* tls);  // picolibc: the thread pointer its TLS (errno) uses
int uwb_mcu_main();  // the image's entry point (C++ forbids calling main)
void uwb_mcu_reset();
}

namespace uwb::mcu {
namespace {

constexpr uint32_t kStackPaint = 0x5AC3A55Au;
volatile uint32_t* const kCpacr = reinterpret_cast<volatile uint32_t*>(0xE000ED88u);  // ARMv7-M ARM B3.2.20

[[noreturn]] void Fault() {
  SemihostWrite("FAULT: processor exception\n");
  SemihostExit(false);
}

[[noreturn]] void Unexpected() {
  SemihostWrite("FAULT: unexpected interrupt\n");
  SemihostExit(false);
}

// Current stack pointer.
uint32_t* StackPointer() {
  uint32_t* sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

}  // namespace

size_t StackUsedBytes() {
  const uint32_t* p = __stack_bottom;
  while (p < __stack_top && *p == kStackPaint) ++p;
  return size_t(reinterpret_cast<const uint8_t*>(__stack_top) - reinterpret_cast<const uint8_t*>(p));
}

size_t StackSizeBytes() {
  return size_t(reinterpret_cast<const uint8_t*>(__stack_top) - reinterpret_cast<const uint8_t*>(__stack_bottom));
}

}  // namespace uwb::mcu

void uwb_mcu_reset() {
  using namespace uwb::mcu;
  *kCpacr |= 0xFu << 20;  // CP10 and CP11 full access: the FPU
  __asm__ volatile("dsb\n isb" ::: "memory");
  for (uint32_t *src = __data_source, *dst = __data_start; dst < __data_end;) *dst++ = *src++;
  for (uint32_t* p = __bss_start; p < __bss_end;) *p++ = 0;
  _set_tls(__tls_base);
  for (uint32_t *p = __stack_bottom, *end = StackPointer() - 16; p < end;) *p++ = kStackPaint;
  for (auto** f = __init_array_start; f < __init_array_end; ++f) (**f)();
  SemihostExit(uwb_mcu_main() == 0);
}

// ARMv7-M vector table: initial SP, reset, then the system exceptions and 32 external interrupts.
namespace {
using Handler = void (*)();
}
__attribute__((section(".vectors"), used)) const Handler kVectorTable[16 + 32] = {
    reinterpret_cast<Handler>(__stack_top),
    uwb_mcu_reset,
    uwb::mcu::Fault,  // NMI
    uwb::mcu::Fault,  // HardFault
    uwb::mcu::Fault,  // MemManage
    uwb::mcu::Fault,  // BusFault
    uwb::mcu::Fault,  // UsageFault
    nullptr, nullptr, nullptr, nullptr,
    uwb::mcu::Unexpected,  // SVCall
    uwb::mcu::Unexpected,  // DebugMonitor
    nullptr,
    uwb::mcu::Unexpected,  // PendSV
    uwb::mcu::Unexpected,  // SysTick (polled, never enabled as an interrupt)
    uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected,
    uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected,
    uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected,
    uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected,
    uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected,
    uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected,
    uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected,
    uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected, uwb::mcu::Unexpected,
};
