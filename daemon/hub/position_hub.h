// PositionHub: fan-out of PositionUpdates from the estimator to any number of subscribers
// (gRPC / WebSocket streams, history writer).
//
// Publish() never waits for a subscriber: each subscriber has its own bounded ring, allocated when it
// subscribes; when a ring is full the OLDEST update is overwritten and counted as dropped, per
// subscriber (Subscription::dropped()) and globally (PositionHub::dropped(), metric
// uwbd_hub_dropped_total). The publisher only takes short per-ring locks that a consumer holds for
// one slot copy, and never allocates.
//
// Consumers either block in Pop(timeout) on their own thread, or pass `on_ready` and drain with
// TryPop() from their event loop (e.g. on_ready posts to an io_context).
//
// Ownership: Subscribe() returns a shared_ptr; the hub keeps another until Unsubscribe() or the hub's
// destruction, both of which close the subscription (Pop returns false at once, TryPop drains what is
// left). A Subscription may outlive the hub.
// Thread-safety: every method of both classes is safe from any thread. Publish may be called from
// several threads; updates from one publisher thread reach each subscriber in order.
//
// Events (issue 14): state changes that are not positions (firmware rollouts: topic "rollout") go
// through the same hub as HubEvents: PublishEvent() offers one to every EventSubscription
// (SubscribeEvents), each with its own bounded queue, the oldest overwritten and counted when full,
// like positions but on separate queues, so a burst of events never pushes positions out and a
// stream of positions never hides an event. Events are rare; publishing one copies its strings.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "daemon/hub/position_update.h"

namespace uwb {

class Counter;
class Gauge;
class MetricsRegistry;

struct SubscriptionOptions {
  // Ring size in updates (>= 1). Memory: capacity * sizeof(PositionUpdate).
  size_t capacity = 256;
  // Called on the publisher's thread when the ring goes from empty to non-empty. Must be cheap and
  // must not block or call back into the hub's Subscribe/Unsubscribe; typically posts a drain task.
  // Edge-triggered: the consumer must TryPop() until it returns false to be called again.
  std::function<void()> on_ready;
  // For logs and diagnostics only.
  std::string name;
};

class Subscription {
 public:
  explicit Subscription(SubscriptionOptions options);
  Subscription(const Subscription&) = delete;
  Subscription& operator=(const Subscription&) = delete;

  // Oldest queued update into *out; false if the ring is empty. Never blocks on the publisher.
  bool TryPop(PositionUpdate* out);
  // Waits up to `timeout` for an update; false on timeout or when closed and empty.
  bool Pop(PositionUpdate* out, std::chrono::nanoseconds timeout);

  // Updates overwritten because this subscriber was too slow.
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  // Updates offered to this subscriber since it subscribed (= popped + dropped + size()).
  uint64_t offered() const { return offered_.load(std::memory_order_relaxed); }
  size_t size() const;
  size_t capacity() const { return ring_.size(); }
  bool closed() const { return closed_.load(std::memory_order_acquire); }
  const std::string& name() const { return options_.name; }

 private:
  friend class PositionHub;
  // Returns true if an old update was overwritten. No-op on a closed subscription.
  bool Push(const PositionUpdate& u);
  void Close();

  SubscriptionOptions options_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<PositionUpdate> ring_;
  size_t head_ = 0;   // index of the oldest element
  size_t count_ = 0;
  std::atomic<bool> closed_{false};
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> offered_{0};
};

// One event: `topic` names the kind ("rollout"), `json` is its payload (the JSON mapping of the
// topic's API message, e.g. uwb.v1.api.RolloutEvent).
struct HubEvent {
  std::string topic;
  std::string json;
};

class EventSubscription {
 public:
  explicit EventSubscription(size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}
  // Waits up to `timeout` for an event; false on timeout or when closed and empty.
  bool Pop(HubEvent* out, std::chrono::nanoseconds timeout);
  bool TryPop(HubEvent* out);
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  bool closed() const { return closed_.load(std::memory_order_acquire); }

 private:
  friend class PositionHub;
  void Push(const HubEvent& e);
  void Close();

  const size_t capacity_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<HubEvent> queue_;  // oldest first
  std::atomic<bool> closed_{false};
  std::atomic<uint64_t> dropped_{0};
};

class PositionHub {
 public:
  // `metrics` may be null; otherwise the hub registers uwbd_hub_published_total,
  // uwbd_hub_dropped_total and uwbd_hub_subscribers in it (it must outlive the hub).
  explicit PositionHub(MetricsRegistry* metrics = nullptr);
  ~PositionHub();
  PositionHub(const PositionHub&) = delete;
  PositionHub& operator=(const PositionHub&) = delete;

  std::shared_ptr<Subscription> Subscribe(SubscriptionOptions options);
  // Removes and closes `s`; a no-op if it is not subscribed (any more).
  void Unsubscribe(const std::shared_ptr<Subscription>& s);

  // Offers `u` to every current subscriber. Never blocks on a consumer, never allocates.
  void Publish(const PositionUpdate& u);

  // Events: as above, on their own queues (`capacity` events each).
  std::shared_ptr<EventSubscription> SubscribeEvents(size_t capacity = 256);
  void UnsubscribeEvents(const std::shared_ptr<EventSubscription>& s);
  void PublishEvent(const HubEvent& e);

  uint64_t published() const { return published_.load(std::memory_order_relaxed); }
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  size_t subscriber_count() const;

 private:
  using List = std::vector<std::shared_ptr<Subscription>>;
  std::shared_ptr<const List> Snapshot() const;

  mutable std::mutex mu_;  // guards subscribers_ (the pointer, not the list: lists are immutable)
  std::shared_ptr<const List> subscribers_;
  std::vector<std::shared_ptr<EventSubscription>> event_subscribers_;  // guarded by mu_
  std::atomic<uint64_t> published_{0};
  std::atomic<uint64_t> dropped_{0};
  Counter* published_metric_ = nullptr;
  Counter* dropped_metric_ = nullptr;
  Gauge* subscribers_metric_ = nullptr;
};

}  // namespace uwb
