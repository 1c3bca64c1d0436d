#include "daemon/hub/position_hub.h"

#include <algorithm>

#include "daemon/metrics/metrics_registry.h"

namespace uwb {

const char* CrossCheckStateName(CrossCheckState s) {
  switch (s) {
    case CrossCheckState::kNoData: return "no_data";
    case CrossCheckState::kAgree: return "agree";
    case CrossCheckState::kDiverged: return "diverged";
  }
  return "unknown";
}

Subscription::Subscription(SubscriptionOptions options)
    : options_(std::move(options)), ring_(std::max<size_t>(options_.capacity, 1)) {}

bool Subscription::Push(const PositionUpdate& u) {
  bool overwrote = false;
  bool was_empty = false;
  {
    std::lock_guard lock(mu_);
    if (closed_.load(std::memory_order_relaxed)) return false;
    offered_.fetch_add(1, std::memory_order_relaxed);
    was_empty = count_ == 0;
    if (count_ == ring_.size()) {
      ring_[head_] = u;  // overwrite the oldest; it becomes the newest
      head_ = (head_ + 1) % ring_.size();
      dropped_.fetch_add(1, std::memory_order_relaxed);
      overwrote = true;
    } else {
      ring_[(head_ + count_) % ring_.size()] = u;
      ++count_;
    }
  }
  cv_.notify_one();
  if (was_empty && options_.on_ready) options_.on_ready();
  return overwrote;
}

bool Subscription::TryPop(PositionUpdate* out) {
  std::lock_guard lock(mu_);
  if (count_ == 0) return false;
  *out = ring_[head_];
  head_ = (head_ + 1) % ring_.size();
  --count_;
  return true;
}

bool Subscription::Pop(PositionUpdate* out, std::chrono::nanoseconds timeout) {
  std::unique_lock lock(mu_);
  if (!cv_.wait_for(lock, timeout, [this] { return count_ > 0 || closed_.load(std::memory_order_relaxed); })) {
    return false;
  }
  if (count_ == 0) return false;  // closed and drained
  *out = ring_[head_];
  head_ = (head_ + 1) % ring_.size();
  --count_;
  return true;
}

size_t Subscription::size() const {
  std::lock_guard lock(mu_);
  return count_;
}

void Subscription::Close() {
  {
    std::lock_guard lock(mu_);
    closed_.store(true, std::memory_order_release);
  }
  cv_.notify_all();
}

PositionHub::PositionHub(MetricsRegistry* metrics) : subscribers_(std::make_shared<const List>()) {
  if (metrics != nullptr) {
    published_metric_ = &metrics->AddCounter("uwbd_hub_published_total", "Position updates published to the hub.");
    dropped_metric_ = &metrics->AddCounter(
        "uwbd_hub_dropped_total", "Position updates lost by slow hub subscribers (oldest first).");
    subscribers_metric_ = &metrics->AddGauge("uwbd_hub_subscribers", "Current hub subscribers.");
  }
}

PositionHub::~PositionHub() {
  std::shared_ptr<const List> list;
  {
    std::lock_guard lock(mu_);
    list = std::move(subscribers_);
    subscribers_ = std::make_shared<const List>();
  }
  for (const auto& s : *list) s->Close();
  std::vector<std::shared_ptr<EventSubscription>> events;
  {
    std::lock_guard lock(mu_);
    events.swap(event_subscribers_);
  }
  for (const auto& s : events) s->Close();
}

std::shared_ptr<const PositionHub::List> PositionHub::Snapshot() const {
  std::lock_guard lock(mu_);
  return subscribers_;
}

std::shared_ptr<Subscription> PositionHub::Subscribe(SubscriptionOptions options) {
  auto s = std::make_shared<Subscription>(std::move(options));
  size_t n = 0;
  {
    std::lock_guard lock(mu_);
    auto next = std::make_shared<List>(*subscribers_);
    next->push_back(s);
    n = next->size();
    subscribers_ = std::move(next);
  }
  if (subscribers_metric_ != nullptr) subscribers_metric_->Set(static_cast<double>(n));
  return s;
}

void PositionHub::Unsubscribe(const std::shared_ptr<Subscription>& s) {
  if (!s) return;
  size_t n = 0;
  bool found = false;
  {
    std::lock_guard lock(mu_);
    auto next = std::make_shared<List>();
    next->reserve(subscribers_->size());
    for (const auto& x : *subscribers_) {
      if (x == s) found = true;
      else next->push_back(x);
    }
    n = next->size();
    if (found) subscribers_ = std::move(next);
  }
  if (!found) return;
  s->Close();
  if (subscribers_metric_ != nullptr) subscribers_metric_->Set(static_cast<double>(n));
}

void PositionHub::Publish(const PositionUpdate& u) {
  const std::shared_ptr<const List> list = Snapshot();
  uint64_t drops = 0;
  for (const auto& s : *list) {
    if (s->Push(u)) ++drops;
  }
  published_.fetch_add(1, std::memory_order_relaxed);
  if (published_metric_ != nullptr) published_metric_->Increment();
  if (drops > 0) {
    dropped_.fetch_add(drops, std::memory_order_relaxed);
    if (dropped_metric_ != nullptr) dropped_metric_->Increment(drops);
  }
}

void EventSubscription::Push(const HubEvent& e) {
  {
    std::lock_guard lock(mu_);
    if (closed_.load(std::memory_order_relaxed)) return;
    if (queue_.size() == capacity_) {
      queue_.erase(queue_.begin());
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    queue_.push_back(e);
  }
  cv_.notify_one();
}

bool EventSubscription::TryPop(HubEvent* out) {
  std::lock_guard lock(mu_);
  if (queue_.empty()) return false;
  *out = std::move(queue_.front());
  queue_.erase(queue_.begin());
  return true;
}

bool EventSubscription::Pop(HubEvent* out, std::chrono::nanoseconds timeout) {
  std::unique_lock lock(mu_);
  if (!cv_.wait_for(lock, timeout, [this] { return !queue_.empty() || closed_.load(std::memory_order_relaxed); })) {
    return false;
  }
  if (queue_.empty()) return false;
  *out = std::move(queue_.front());
  queue_.erase(queue_.begin());
  return true;
}

void EventSubscription::Close() {
  {
    std::lock_guard lock(mu_);
    closed_.store(true, std::memory_order_release);
  }
  cv_.notify_all();
}

std::shared_ptr<EventSubscription> PositionHub::SubscribeEvents(size_t capacity) {
  auto s = std::make_shared<EventSubscription>(capacity);
  std::lock_guard lock(mu_);
  event_subscribers_.push_back(s);
  return s;
}

void PositionHub::UnsubscribeEvents(const std::shared_ptr<EventSubscription>& s) {
  if (!s) return;
  {
    std::lock_guard lock(mu_);
    std::erase(event_subscribers_, s);
  }
  s->Close();
}

void PositionHub::PublishEvent(const HubEvent& e) {
  std::vector<std::shared_ptr<EventSubscription>> list;
  {
    std::lock_guard lock(mu_);
    list = event_subscribers_;
  }
  for (const auto& s : list) s->Push(e);
}

size_t PositionHub::subscriber_count() const { return Snapshot()->size(); }

}  // namespace uwb
