// No heap on the MCU: this file gives the C++ runtime what it references without allocating.
//   * Allocation fails to link: the images link with -Wl,--wrap= for malloc, calloc, realloc, free,
//     sbrk and operator new/new[] (platform/CMakeLists.txt) and, unless an image links the heap
//     trap (heap_trap.cpp: a call ends the run), nothing defines the __wrap_ symbols, so code that
//     can reach any of them is an "undefined reference to __wrap_..." error.
//     firmware/mcu/size_report.py checks that no allocator is in the linked image.
//   * operator delete is referenced by the deleting destructors of classes with a virtual
//     destructor (hal::Radio); nothing is ever allocated, so a call is a bug: it ends the run.
//   * __cxa_pure_virtual: a pure virtual call is a bug too.
//   * __cxa_atexit / __aeabi_atexit: destructors of static objects never run on bare metal (the
//     return of uwb_mcu_main ends the image), so registering one does nothing.
#include <cstddef>

#include "firmware/mcu/platform/semihost.h"

namespace {
[[noreturn]] void Bug(const char* what) {
  uwb::mcu::SemihostWrite(what);
  uwb::mcu::SemihostExit(false);
}
}  // namespace

void operator delete(void*) noexcept { Bug("FAULT: operator delete called (no heap)\n"); }
void operator delete(void*, std::size_t) noexcept { Bug("FAULT: operator delete called (no heap)\n"); }

extern "C" {
void __cxa_pure_virtual() { Bug("FAULT: pure virtual call\n"); }
int __cxa_atexit(void (*)(void*), void*, void*) { return 0; }
int __aeabi_atexit(void*, void (*)(void*), void*) { return 0; }
void* __dso_handle = nullptr;
}
