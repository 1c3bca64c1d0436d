#include "core/protocol/replay_window.h"

namespace uwb {

static_assert(ReplayWindow::kWindowSize % 64 == 0);

bool ReplayWindow::Seen(uint64_t offset) const {
  return ((bits_[offset / 64] >> (offset % 64)) & 1u) != 0;
}

ReplayWindow::Verdict ReplayWindow::Check(uint64_t counter) const {
  if (!any_ || counter > highest_) return Verdict::kNew;
  const uint64_t offset = highest_ - counter;
  if (offset >= kWindowSize) return Verdict::kTooOld;
  return Seen(offset) ? Verdict::kDuplicate : Verdict::kNew;
}

void ReplayWindow::ShiftBy(uint64_t n) {
  // Moves every bit n positions towards older offsets; bits beyond the window fall off.
  if (n >= kWindowSize) {
    bits_.fill(0);
    return;
  }
  const size_t words = static_cast<size_t>(n / 64);
  const unsigned bits = static_cast<unsigned>(n % 64);
  for (size_t w = kWords; w-- > 0;) {
    uint64_t v = 0;
    if (w >= words) {
      const size_t src = w - words;
      v = bits_[src] << bits;
      if (bits != 0 && src > 0) v |= bits_[src - 1] >> (64 - bits);
    }
    bits_[w] = v;
  }
}

void ReplayWindow::Accept(uint64_t counter) {
  if (Check(counter) != Verdict::kNew) return;
  if (!any_) {
    any_ = true;
    highest_ = counter;
    bits_.fill(0);
    bits_[0] = 1;
    return;
  }
  if (counter > highest_) {
    ShiftBy(counter - highest_);
    highest_ = counter;
    bits_[0] |= 1;
    return;
  }
  const uint64_t offset = highest_ - counter;
  bits_[offset / 64] |= uint64_t{1} << (offset % 64);
}

void ReplayWindow::Reset() {
  bits_.fill(0);
  highest_ = 0;
  any_ = false;
}

}  // namespace uwb
