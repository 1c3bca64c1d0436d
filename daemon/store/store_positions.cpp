// Store: batched position history, queries, retention and downsampling.
//
// Durability: samples are buffered in memory and written in one synchronous=NORMAL transaction per
// batch, so kill -9 loses at most the last (unflushed) batch; see store.h and docs/operations.md.
#include <vector>

#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"
#include "daemon/store/validation.h"

namespace uwb {

using store_internal::FromDb;
using store_internal::Guard;
using store_internal::ToDb;

namespace {

constexpr const char* kColumns =
    "tag_id, t_ns, source, x_m, y_m, z_m, cxx, cxy, cxz, cyy, cyz, czz, quality";

PositionRecord ReadPosition(const Statement& s) {
  PositionRecord p;
  p.tag_id = FromDb(s.Int(0));
  p.t_ns = s.Int(1);
  p.source = s.Int(2) == 1 ? PositionSource::kTag : PositionSource::kServer;
  p.x_m = s.Real(3);
  p.y_m = s.Real(4);
  p.z_m = s.Real(5);
  for (int i = 0; i < 6; ++i) p.cov_m2[static_cast<size_t>(i)] = s.Real(6 + i);
  p.quality = s.Real(12);
  return p;
}

constexpr int64_t kNsPerMs = 1'000'000;
constexpr int64_t kNsPerDay = 86'400'000'000'000;

}  // namespace

Status Store::AppendPositions(std::span<const PositionRecord> samples) {
  for (const PositionRecord& p : samples) {
    if (Status s = ValidatePosition(p); !s.ok()) return s;
  }
  pending_positions_.insert(pending_positions_.end(), samples.begin(), samples.end());
  if (pending_positions_.size() < options_.position_batch_size) return Status::Ok();
  Status flushed = FlushPositions();
  const size_t cap = kMaxBufferedBatches * options_.position_batch_size;
  if (!flushed.ok() && pending_positions_.size() > cap) {
    const size_t excess = pending_positions_.size() - cap;
    pending_positions_.erase(pending_positions_.begin(),
                             pending_positions_.begin() + static_cast<std::ptrdiff_t>(excess));
    dropped_positions_ += excess;
  }
  return flushed;
}

Result<std::vector<PositionRecord>> Store::QueryPositions(uint64_t tag_id, int64_t t0_ns,
                                                               int64_t t1_ns, size_t limit,
                                                               std::optional<PositionSource> source) {
  return Guard("query positions", [&]() -> Result<std::vector<PositionRecord>> {
    FlushLocked();
    std::vector<PositionRecord> out;
    const std::string sql = std::string("SELECT ") + kColumns +
                            " FROM position_history WHERE tag_id = ?1 AND t_ns >= ?2 AND t_ns < ?3" +
                            (source ? " AND source = ?5" : "") + " ORDER BY t_ns, source LIMIT ?4";
    auto s = db_->Prepare(sql);
    s->Bind(1, ToDb(tag_id));
    s->Bind(2, t0_ns);
    s->Bind(3, t1_ns);
    s->Bind(4, static_cast<int64_t>(std::min<size_t>(limit, INT64_MAX)));
    if (source) s->Bind(5, static_cast<int64_t>(*source));
    while (s->Step()) out.push_back(ReadPosition(*s));
    return out;
  });
}

Result<std::vector<PositionRecord>> Store::LatestPositions() {
  return Guard("latest positions", [&]() -> Result<std::vector<PositionRecord>> {
    FlushLocked();
    std::vector<PositionRecord> out;
    auto s = db_->Prepare(std::string("SELECT ") + kColumns +
                          " FROM position_latest ORDER BY tag_id, source");
    while (s->Step()) out.push_back(ReadPosition(*s));
    return out;
  });
}

Result<PruneReport> Store::PruneHistory(const HistoryPolicy& policy, int64_t now_ns) {
  if (policy.retention_days && *policy.retention_days < 0) {
    return Status(StatusCode::kInvalidArgument, "retention_days must be >= 0");
  }
  if (policy.downsample_interval_ms &&
      (*policy.downsample_interval_ms <= 0 || policy.downsample_older_than_ms < 0)) {
    return Status(StatusCode::kInvalidArgument,
                       "downsample_interval_ms must be > 0 and downsample_older_than_ms >= 0");
  }
  return Guard("prune position history", [&]() -> Result<PruneReport> {
    FlushLocked();
    std::vector<int64_t> tags;
    {
      auto s = db_->Prepare("SELECT DISTINCT tag_id FROM position_latest ORDER BY tag_id");
      while (s->Step()) tags.push_back(s->Int(0));
    }
    PruneReport report;
    for (int64_t tag : tags) {
      Transaction txn(*db_, Durability::kNormal);
      if (policy.retention_days) {
        auto s = db_->Prepare("DELETE FROM position_history WHERE tag_id = ?1 AND t_ns < ?2");
        s->Bind(1, tag);
        s->Bind(2, now_ns - *policy.retention_days * kNsPerDay);
        s->Run();
        report.deleted_by_retention += db_->Changes();
      }
      if (policy.downsample_interval_ms) {
        // Within each aligned interval [k*I, (k+1)*I) before the cutoff keep only the earliest
        // sample per source: delete every sample that has an earlier one in its interval.
        auto s = db_->Prepare(
            "DELETE FROM position_history AS p WHERE p.tag_id = ?1 AND p.t_ns < ?2 AND EXISTS("
            "SELECT 1 FROM position_history AS q WHERE q.tag_id = ?1 AND q.source = p.source"
            " AND q.t_ns >= (p.t_ns / ?3) * ?3 AND q.t_ns < p.t_ns)");
        s->Bind(1, tag);
        s->Bind(2, now_ns - policy.downsample_older_than_ms * kNsPerMs);
        s->Bind(3, *policy.downsample_interval_ms * kNsPerMs);
        s->Run();
        report.deleted_by_downsampling += db_->Changes();
      }
      txn.Commit();
    }
    return report;
  });
}

}  // namespace uwb
