// Heap trap of the MCU images (uwb_mcu_image HEAP_TRAP): the allocation entry points that the
// images wrap (-Wl,--wrap=, platform/CMakeLists.txt) end the run as a failure when called. Images
// without it do not link at all when their code can reach an allocation.
#include <cstddef>
#include <new>

#include "firmware/mcu/platform/semihost.h"

namespace {
[[noreturn]] void HeapUsed(const char* what) {
  uwb::mcu::SemihostWrite("FAULT: heap allocation (");
  uwb::mcu::SemihostWrite(what);
  uwb::mcu::SemihostWrite(") in an image without a heap\n");
  uwb::mcu::SemihostExit(false);
}
}  // namespace

extern "C" {
void* __wrap_malloc(size_t) { HeapUsed("malloc"); }
void* __wrap_calloc(size_t, size_t) { HeapUsed("calloc"); }
void* __wrap_realloc(void*, size_t) { HeapUsed("realloc"); }
void __wrap_free(void* p) {
  if (p != nullptr) HeapUsed("free");
}
void* __wrap_sbrk(ptrdiff_t) { HeapUsed("sbrk"); }
void* __wrap_aligned_alloc(size_t, size_t) { HeapUsed("aligned_alloc"); }
void* __wrap_memalign(size_t, size_t) { HeapUsed("memalign"); }
int __wrap_posix_memalign(void**, size_t, size_t) { HeapUsed("posix_memalign"); }
// operator new and new[] (plain, nothrow, aligned), by their Itanium ABI names on 32-bit ARM.
void* __wrap__Znwj(size_t) { HeapUsed("operator new"); }
void* __wrap__Znaj(size_t) { HeapUsed("operator new[]"); }
void* __wrap__ZnwjRKSt9nothrow_t(size_t, const std::nothrow_t&) { HeapUsed("operator new"); }
void* __wrap__ZnajRKSt9nothrow_t(size_t, const std::nothrow_t&) { HeapUsed("operator new[]"); }
void* __wrap__ZnwjSt11align_val_t(size_t, std::align_val_t) { HeapUsed("operator new"); }
void* __wrap__ZnajSt11align_val_t(size_t, std::align_val_t) { HeapUsed("operator new[]"); }
}
