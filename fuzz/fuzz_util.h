// Helpers shared by the fuzz targets (fuzz/*_fuzz.cpp): invariant checks that abort with a message
// (libFuzzer then saves the input as a crash) and hex constants. Host-only, test code.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

// FUZZ_CHECK(cond, "what"): aborts when an invariant of the code under test does not hold.
#define FUZZ_CHECK(cond, what)                                                          \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s (%s)\n", __FILE__, __LINE__, #cond, what); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)

namespace uwb::fuzz {

// The bytes of a hex literal of exactly 2*N digits (constants copied from tests/protocol/golden).
template <size_t N>
std::array<uint8_t, N> HexBytes(std::string_view hex) {
  std::array<uint8_t, N> out{};
  auto nibble = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
  };
  FUZZ_CHECK(hex.size() == 2 * N, "hex constant length");
  for (size_t i = 0; i < N; ++i) {
    const int hi = nibble(hex[2 * i]), lo = nibble(hex[2 * i + 1]);
    FUZZ_CHECK(hi >= 0 && lo >= 0, "hex constant digit");
    out[i] = static_cast<uint8_t>(hi * 16 + lo);
  }
  return out;
}

}  // namespace uwb::fuzz
