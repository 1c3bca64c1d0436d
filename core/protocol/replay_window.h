// ReplayWindow: sliding-window replay protection over the 64-bit message counter of one peer and
// direction (the scheme of IPsec/DTLS, RFC 4303 section 3.4.3, with a 128-entry bitmap).
//
// The window remembers the highest counter accepted and which of the kWindowSize counters ending at
// it have been seen. A counter is
//   kNew        higher than the highest, or inside the window and not yet seen (reordering);
//   kDuplicate  inside the window and already seen;
//   kTooOld     lower than highest - (kWindowSize - 1).
// Use it in two steps: Check() before authenticating, Accept() only after the frame authenticated,
// so forged frames can never move the window. Any jump forward is accepted (a board that rebooted
// starts a new counter epoch far ahead; see docs/protocol.md).
//
// Fixed size, no heap. Not thread-safe: one receiver thread per window.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace uwb {

class ReplayWindow {
 public:
  static constexpr size_t kWindowSize = 128;

  enum class Verdict : uint8_t { kNew, kDuplicate, kTooOld };

  Verdict Check(uint64_t counter) const;

  // Marks `counter` as seen. REQUIRES: Check(counter) == kNew (otherwise nothing changes).
  void Accept(uint64_t counter);

  // Forgets everything: the next counter of any value is new.
  void Reset();

  bool empty() const { return !any_; }
  // Highest accepted counter; 0 when empty().
  uint64_t highest() const { return highest_; }

 private:
  static constexpr size_t kWords = kWindowSize / 64;
  bool Seen(uint64_t offset) const;  // offset = highest_ - counter, < kWindowSize
  void ShiftBy(uint64_t n);

  // bits_[w] bit b set: counter highest_ - (64 * w + b) has been seen.
  std::array<uint64_t, kWords> bits_{};
  uint64_t highest_ = 0;
  bool any_ = false;
};

}  // namespace uwb
