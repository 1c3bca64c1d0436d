// HistoryBatcher: position samples and devices' last-seen times, collected on the core thread and
// handed to the store as one batch every `batch_ms` (one synchronous=NORMAL transaction; a crash
// loses at most one batch). It also runs the history policy: samples older than retention_days are
// deleted and samples older than downsample_after_hours thinned to one per tag, source and
// downsample_ms, every 10 minutes (and with the first batch).
// Time: `now` of each call (mono for the batch period, wall for the pruning horizon).
// Thread-safety: none; the core thread only. Memory: the two vectors are reused between batches.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/common/scalar.h"
#include "daemon/core/clock.h"
#include "daemon/core/store_executor.h"
#include "daemon/store/store_types.h"

namespace uwb {

struct HistoryOptions {
  uint32_t retention_days = 30;           // 0 = forever
  uint32_t batch_ms = 250;                // at least 1
  uint32_t downsample_ms = 1000;          // 0 = off
  uint32_t downsample_after_hours = 24;
};

// A device was heard (last_seen_ms), maybe with a new firmware version.
struct DeviceTouch {
  uint64_t device_id = 0;
  int64_t seen_at_ms = 0;
  std::optional<std::string> firmware_version;
};

class HistoryBatcher {
 public:
  HistoryBatcher(HistoryOptions options, StoreExecutor& store);

  void set_options(HistoryOptions options);
  const HistoryOptions& options() const { return options_; }

  // Adds one sample (ignored unless position and covariance are finite). `t_ns`: wall time.
  void Append(uint64_t tag, int64_t t_ns, PositionSource source, const Vector3& p, const Matrix3& cov);
  void Touch(DeviceTouch touch) { touches_.push_back(std::move(touch)); }

  // Posts a batch if batch_ms passed since the last one (or always with `force`, which never prunes).
  void OnTick(const Now& now, bool force = false);
  // Monotonic time of the next batch.
  int64_t next_due_ns() const;
  size_t pending_samples() const { return samples_.size(); }

 private:
  HistoryOptions options_;
  StoreExecutor& store_;
  std::vector<PositionRecord> samples_;
  std::vector<DeviceTouch> touches_;
  std::optional<int64_t> last_post_ns_;   // mono time of the last batch (none yet: the next tick posts)
  std::optional<int64_t> last_prune_ns_;  // mono time of the last pruning (none yet: the first batch prunes)
};

}  // namespace uwb
