#include "firmware/mcu/platform/semihost.h"

namespace uwb::mcu {
namespace {

// Operation numbers and exit reasons of the ARM semihosting specification (v2, "SYS_WRITE0",
// "SYS_EXIT" with ADP_Stopped_ApplicationExit / ADP_Stopped_RunTimeErrorUnknown).
constexpr uint32_t kSysWrite0 = 0x04;
constexpr uint32_t kSysExit = 0x18;
constexpr uint32_t kApplicationExit = 0x20026;
constexpr uint32_t kRunTimeErrorUnknown = 0x20023;

uint32_t Call(uint32_t op, const void* arg) {
  register uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

}  // namespace

void SemihostWrite(const char* text) { Call(kSysWrite0, text); }

void SemihostExit(bool ok) {
  // On AArch32 the parameter is the reason itself, not a pointer to a block.
  Call(kSysExit, reinterpret_cast<const void*>(uintptr_t{ok ? kApplicationExit : kRunTimeErrorUnknown}));
  for (;;) {
  }
}

}  // namespace uwb::mcu
