// TokenUseRecorder: when each API token was last used (issue 10: `last_used_ms` stayed 0), written
// to the store in batches, never once per request.
//
// Authorize() calls Note(token id) for every request whose token verifies; that only updates a small
// in-memory map (token id -> latest use, one entry per valid token). A batch (one StoreRunner::Post
// running Store::TouchApiTokens, one transaction) is posted at most once per `interval_ms`
// (60 s): by the Note() or FlushIfDue() that finds the interval passed since the last batch. The
// first use after start is written at once. So every token gets at most one store write per
// interval, and a listing shows its last use to within about a minute. Flush() posts what is pending
// regardless (shutdown).
// The clock is injected (ms since the Unix epoch) so that tests can move time without sleeping.
// Ownership: borrows `store`, which must outlive the recorder and every posted batch.
// Thread-safety: all methods from any thread (one mutex; store work is posted, never waited for).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>

#include "daemon/api/store_runner.h"

namespace uwb {

class TokenUseRecorder {
 public:
  using Clock = std::function<int64_t()>;  // ms since the Unix epoch
  static constexpr int64_t kDefaultIntervalMs = 60'000;

  TokenUseRecorder(StoreRunner* store, Clock now_ms, int64_t interval_ms = kDefaultIntervalMs);
  // Notes a use of token `id` now; posts a batch when one is due.
  void Note(const std::string& id);
  // Posts a batch when one is due (called periodically, so that quiet tokens are written too).
  void FlushIfDue();
  // Posts whatever is pending now (shutdown).
  void Flush();

 private:
  // REQUIRES mu_ held. Posts the pending uses (if any) as one batch.
  void PostLocked(int64_t now);

  StoreRunner* store_;
  Clock now_ms_;
  const int64_t interval_ms_;
  std::mutex mu_;
  std::map<std::string, int64_t> pending_;  // token id -> latest use not yet posted
  bool posted_any_ = false;
  int64_t last_post_ms_ = 0;
};

}  // namespace uwb
