#include "daemon/core/history_batcher.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <memory>

namespace uwb {
namespace {

constexpr int64_t kPruneEveryNs = 600'000'000'000;  // 10 minutes

}  // namespace

HistoryBatcher::HistoryBatcher(HistoryOptions options, StoreExecutor& store) : store_(store) {
  set_options(options);
  samples_.reserve(1024);
}

void HistoryBatcher::set_options(HistoryOptions options) {
  options.batch_ms = std::max<uint32_t>(1, options.batch_ms);
  options_ = options;
}

void HistoryBatcher::Append(uint64_t tag, int64_t t_ns, PositionSource source, const Vector3& p,
                            const Matrix3& cov) {
  if (!p.allFinite() || !cov.allFinite()) return;
  PositionRecord r;
  r.tag_id = tag;
  r.t_ns = t_ns;
  r.source = source;
  r.x_m = double(p.x());
  r.y_m = double(p.y());
  r.z_m = double(p.z());
  r.cov_m2 = {double(cov(0, 0)), double(cov(0, 1)), double(cov(0, 2)), double(cov(1, 1)), double(cov(1, 2)),
              double(cov(2, 2))};
  // Quality: the horizontal 1-sigma position uncertainty, metres.
  r.quality = std::sqrt(std::max(0.0, r.cov_m2[0] + r.cov_m2[3]));
  samples_.push_back(r);
}

int64_t HistoryBatcher::next_due_ns() const {
  return last_post_ns_ ? *last_post_ns_ + int64_t(options_.batch_ms) * 1'000'000 : INT64_MIN / 2;
}

void HistoryBatcher::OnTick(const Now& now, bool force) {
  if (!force && now.mono_ns < next_due_ns()) return;
  last_post_ns_ = now.mono_ns;
  HistoryPolicy policy;
  if (options_.retention_days > 0) policy.retention_days = int(options_.retention_days);
  if (options_.downsample_ms > 0) {
    policy.downsample_interval_ms = int64_t(options_.downsample_ms);
    policy.downsample_older_than_ms = int64_t(options_.downsample_after_hours) * 3'600'000;
  }
  const bool prune = !force && (policy.retention_days || policy.downsample_interval_ms) &&
                     (!last_prune_ns_ || now.mono_ns - *last_prune_ns_ > kPruneEveryNs);
  if (prune) last_prune_ns_ = now.mono_ns;
  if (samples_.empty() && touches_.empty() && !prune) return;
  struct Batch {
    std::vector<PositionRecord> samples;
    std::vector<DeviceTouch> touches;
  };
  auto batch = std::make_shared<Batch>();
  batch->samples.swap(samples_);
  batch->touches.swap(touches_);
  samples_.reserve(batch->samples.capacity());
  OnStore(store_, [batch, prune, policy, wall_ns = now.wall_ns](Store& s) {
    for (DeviceTouch& t : batch->touches) s.TouchDevice(t.device_id, t.seen_at_ms, std::move(t.firmware_version));
    if (!batch->samples.empty()) {
      if (auto st = s.AppendPositions(batch->samples); !st.ok()) spdlog::warn("position history: {}", st.ToString());
    }
    if (auto st = s.FlushPositions(); !st.ok()) spdlog::warn("position history flush: {}", st.ToString());
    if (!prune) return;
    auto r = s.PruneHistory(policy, wall_ns);
    if (!r.ok()) {
      spdlog::warn("position history retention: {}", r.status().ToString());
    } else if (r->deleted_by_retention > 0 || r->deleted_by_downsampling > 0) {
      spdlog::info("position history: {} samples older than {} days deleted, {} thinned by downsampling",
                   r->deleted_by_retention, policy.retention_days.value_or(0), r->deleted_by_downsampling);
    }
  });
}

}  // namespace uwb
