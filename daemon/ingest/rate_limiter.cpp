#include "daemon/ingest/rate_limiter.h"

#include <algorithm>
#include <cstring>

namespace uwb {

SourceRateLimiter::SourceRateLimiter(RateLimitOptions options) : options_(options) {
  options_.capacity = std::max<size_t>(options_.capacity, 1);
  size_t n = 1;
  while (n < 2 * options_.capacity) n <<= 1;
  entries_.resize(n);
  mask_ = n - 1;
}

size_t SourceRateLimiter::Slot(const SourceKey& key) const {
  uint64_t a = 0, b = 0;
  std::memcpy(&a, key.data(), 8);
  std::memcpy(&b, key.data() + 8, 8);
  uint64_t h = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full;
  h ^= h >> 29;
  return static_cast<size_t>(h) & mask_;
}

void SourceRateLimiter::Unlink(uint32_t i) {
  Entry& e = entries_[i];
  if (e.prev != kNil) entries_[e.prev].next = e.next;
  else head_ = e.next;
  if (e.next != kNil) entries_[e.next].prev = e.prev;
  else tail_ = e.prev;
  e.prev = e.next = kNil;
}

void SourceRateLimiter::PushFront(uint32_t i) {
  Entry& e = entries_[i];
  e.prev = kNil;
  e.next = head_;
  if (head_ != kNil) entries_[head_].prev = i;
  head_ = i;
  if (tail_ == kNil) tail_ = i;
}

// Backward-shift deletion keeps linear probing correct without tombstones; moved entries keep their
// LRU links (fixed up through their neighbours).
void SourceRateLimiter::Erase(uint32_t i) {
  Unlink(i);
  entries_[i].used = false;
  --size_;
  size_t hole = i;
  size_t j = (hole + 1) & mask_;
  while (entries_[j].used) {
    const size_t home = Slot(entries_[j].key);
    // Move j into the hole if its home is not cyclically in (hole, j].
    const bool in_range = hole <= j ? (home > hole && home <= j) : (home > hole || home <= j);
    if (!in_range) {
      Entry moved = entries_[j];
      const uint32_t to = static_cast<uint32_t>(hole);
      if (moved.prev != kNil) entries_[moved.prev].next = to;
      else head_ = to;
      if (moved.next != kNil) entries_[moved.next].prev = to;
      else tail_ = to;
      entries_[hole] = moved;
      entries_[j].used = false;
      hole = j;
    }
    j = (j + 1) & mask_;
  }
}

uint32_t SourceRateLimiter::FindOrInsert(const SourceKey& key, int64_t now_ns) {
  size_t s = Slot(key);
  while (entries_[s].used) {
    if (entries_[s].key == key) return static_cast<uint32_t>(s);
    s = (s + 1) & mask_;
  }
  if (size_ >= options_.capacity) {
    Erase(tail_);
    ++evictions_;
    s = Slot(key);  // the erase may have shifted entries: probe again for a free slot
    while (entries_[s].used) s = (s + 1) & mask_;
  }
  Entry& e = entries_[s];
  e.key = key;
  e.tokens = options_.burst;
  e.last_ns = now_ns;
  e.used = true;
  e.prev = e.next = kNil;
  ++size_;
  PushFront(static_cast<uint32_t>(s));
  return static_cast<uint32_t>(s);
}

bool SourceRateLimiter::Allow(const SourceKey& key, int64_t now_ns) {
  const uint32_t i = FindOrInsert(key, now_ns);
  Entry& e = entries_[i];
  if (head_ != i) {
    Unlink(i);
    PushFront(i);
  }
  if (now_ns > e.last_ns) {
    e.tokens = std::min(options_.burst, e.tokens + double(now_ns - e.last_ns) * 1e-9 * options_.rate_per_s);
    e.last_ns = now_ns;
  }
  if (e.tokens >= 1.0) {
    e.tokens -= 1.0;
    return true;
  }
  return false;
}

}  // namespace uwb
