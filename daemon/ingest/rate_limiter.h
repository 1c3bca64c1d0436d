// SourceRateLimiter: a token bucket per source address in a bounded table, so a flood from one
// address cannot starve the others (docs/architecture.md, "Gateway ingest").
//
// Each source gets `burst` tokens, refilled at `rate_per_s`; Allow() spends one token or refuses.
// The table holds at most `capacity` sources; when a new source arrives and the table is full, the
// least recently seen source is evicted (it starts again with a full bucket when it comes back, so an
// attacker rotating addresses gains at most one burst per eviction and cannot push out a busy
// legitimate source before every idler one). Lookup is O(1) average: an open-addressing hash of
// fixed size plus an intrusive LRU list; no heap after construction.
//
// Keys: a 16-byte address (IPv4 mapped into IPv6 ::ffff:a.b.c.d) and the UDP port is NOT part of
// the key (a flood from many ports of one host is one source).
// Time: caller's monotonic nanoseconds. Thread-safety: none (the ingest thread owns it).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace uwb {

using SourceKey = std::array<uint8_t, 16>;

struct RateLimitOptions {
  double rate_per_s = 2000;  // sustained datagrams per second per source
  double burst = 400;        // bucket size
  size_t capacity = 4096;    // sources tracked
};

class SourceRateLimiter {
 public:
  explicit SourceRateLimiter(RateLimitOptions options = {});

  // True if the datagram from `key` at `now_ns` may be processed.
  bool Allow(const SourceKey& key, int64_t now_ns);

  size_t size() const { return size_; }
  uint64_t evictions() const { return evictions_; }
  const RateLimitOptions& options() const { return options_; }

 private:
  static constexpr uint32_t kNil = 0xFFFFFFFFu;
  struct Entry {
    SourceKey key{};
    double tokens = 0;
    int64_t last_ns = 0;
    uint32_t prev = kNil;  // LRU list, most recent at head_
    uint32_t next = kNil;
    bool used = false;
  };

  size_t Slot(const SourceKey& key) const;
  uint32_t FindOrInsert(const SourceKey& key, int64_t now_ns);
  void Unlink(uint32_t i);
  void PushFront(uint32_t i);
  void Erase(uint32_t i);

  RateLimitOptions options_;
  std::vector<Entry> entries_;     // open addressing, size = power of two >= 2 * capacity
  size_t mask_ = 0;
  size_t size_ = 0;
  uint32_t head_ = kNil;
  uint32_t tail_ = kNil;
  uint64_t evictions_ = 0;
};

}  // namespace uwb
