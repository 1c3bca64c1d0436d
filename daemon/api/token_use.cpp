#include "daemon/api/token_use.h"

#include <spdlog/spdlog.h>

#include <utility>
#include <vector>

namespace uwb {

TokenUseRecorder::TokenUseRecorder(StoreRunner* store, Clock now_ms, int64_t interval_ms)
    : store_(store), now_ms_(std::move(now_ms)), interval_ms_(interval_ms) {}

void TokenUseRecorder::Note(const std::string& id) {
  const int64_t now = now_ms_();
  std::lock_guard<std::mutex> lock(mu_);
  int64_t& latest = pending_[id];
  if (now > latest) latest = now;
  if (!posted_any_ || now - last_post_ms_ >= interval_ms_) PostLocked(now);
}

void TokenUseRecorder::FlushIfDue() {
  const int64_t now = now_ms_();
  std::lock_guard<std::mutex> lock(mu_);
  if (!posted_any_ || now - last_post_ms_ >= interval_ms_) PostLocked(now);
}

void TokenUseRecorder::Flush() {
  const int64_t now = now_ms_();
  std::lock_guard<std::mutex> lock(mu_);
  PostLocked(now);
}

void TokenUseRecorder::PostLocked(int64_t now) {
  if (pending_.empty()) return;
  std::vector<ApiTokenUse> uses;
  uses.reserve(pending_.size());
  for (const auto& [id, at] : pending_) uses.push_back(ApiTokenUse{id, at});
  pending_.clear();
  posted_any_ = true;
  last_post_ms_ = now;
  store_->Post([uses = std::move(uses)](Store& s) {
    if (Status st = s.TouchApiTokens(uses); !st.ok()) {
      spdlog::warn("api: recording the last use of {} token(s): {}", uses.size(), st.ToString());
    }
  });
}

}  // namespace uwb
