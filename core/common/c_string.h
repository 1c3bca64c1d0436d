// Bounded C-string copy for fixed-size message fields (nanopb char arrays): MCU-clean, no heap.
#pragma once

#include <cstddef>

namespace uwb {

// Copies src into dst[0..cap) and always terminates it (cap >= 1), cutting src to cap - 1
// characters; a null src gives "". Returns the number of characters copied.
inline size_t CopyCString(char* dst, size_t cap, const char* src) {
  size_t i = 0;
  for (; src != nullptr && src[i] != '\0' && i + 1 < cap; ++i) dst[i] = src[i];
  dst[i] = '\0';
  return i;
}

template <size_t N>
size_t CopyCString(char (&dst)[N], const char* src) {
  static_assert(N >= 1, "no room for the terminator");
  return CopyCString(dst, N, src);
}

}  // namespace uwb
