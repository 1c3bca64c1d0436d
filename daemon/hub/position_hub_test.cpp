#include "daemon/hub/position_hub.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

PositionUpdate Update(int64_t t_ns) {
  PositionUpdate u;
  u.tag_device_id = 7;
  u.t_ns = t_ns;
  return u;
}

TEST(PositionHub, SlowSubscriberLosesOldestAndCounts) {
  MetricsRegistry metrics;
  PositionHub hub(&metrics);
  auto slow = hub.Subscribe({.capacity = 4, .on_ready = {}, .name = "slow"});
  auto roomy = hub.Subscribe({.capacity = 64, .on_ready = {}, .name = "roomy"});
  for (int64_t t = 0; t < 10; ++t) hub.Publish(Update(t));

  EXPECT_EQ(hub.published(), 10u);
  EXPECT_EQ(slow->dropped(), 6u);
  EXPECT_EQ(roomy->dropped(), 0u);
  EXPECT_EQ(hub.dropped(), 6u);
  PositionUpdate u;
  for (int64_t want = 6; want < 10; ++want) {
    ASSERT_TRUE(slow->TryPop(&u));
    EXPECT_EQ(u.t_ns, want);
  }
  EXPECT_FALSE(slow->TryPop(&u));
  for (int64_t want = 0; want < 10; ++want) {
    ASSERT_TRUE(roomy->TryPop(&u));
    EXPECT_EQ(u.t_ns, want);
  }
  const std::string text = metrics.RenderPrometheus();
  EXPECT_NE(text.find("\nuwbd_hub_published_total 10\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nuwbd_hub_dropped_total 6\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nuwbd_hub_subscribers 2\n"), std::string::npos) << text;
}

// A consumer that never reads does not hold the publisher back: every Publish returns, the stalled
// ring holds exactly the newest `capacity` updates, and a live consumer running at the same time
// accounts for every update (received + dropped == published).
TEST(PositionHub, StalledSubscriberNeverHoldsBackPublisher) {
  constexpr int64_t kN = 100000;
  PositionHub hub;
  auto stalled = hub.Subscribe({.capacity = 8, .on_ready = {}, .name = "stalled"});
  auto live = hub.Subscribe({.capacity = 1024, .on_ready = {}, .name = "live"});
  std::atomic<bool> done{false};
  uint64_t received = 0;
  int64_t last_t = -1;
  bool ordered = true;
  std::thread consumer([&] {
    PositionUpdate u;
    while (true) {
      if (live->Pop(&u, std::chrono::milliseconds(20))) {
        ++received;
        ordered = ordered && u.t_ns > last_t;
        last_t = u.t_ns;
      } else if (done.load()) {
        break;
      }
    }
  });
  for (int64_t t = 0; t < kN; ++t) hub.Publish(Update(t));
  done = true;
  consumer.join();

  EXPECT_EQ(hub.published(), static_cast<uint64_t>(kN));
  EXPECT_EQ(stalled->size(), 8u);
  EXPECT_EQ(stalled->dropped(), static_cast<uint64_t>(kN - 8));
  EXPECT_EQ(received + live->dropped(), static_cast<uint64_t>(kN));
  EXPECT_TRUE(ordered);
  EXPECT_EQ(hub.dropped(), stalled->dropped() + live->dropped());
  PositionUpdate u;
  ASSERT_TRUE(stalled->TryPop(&u));
  EXPECT_EQ(u.t_ns, kN - 8);
}

TEST(PositionHub, PopWaitsWithTimeout) {
  PositionHub hub;
  auto s = hub.Subscribe({});
  PositionUpdate u;
  EXPECT_FALSE(s->Pop(&u, std::chrono::milliseconds(10)));
  std::thread publisher([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    hub.Publish(Update(42));
  });
  EXPECT_TRUE(s->Pop(&u, std::chrono::seconds(10)));
  EXPECT_EQ(u.t_ns, 42);
  publisher.join();
}

TEST(PositionHub, UnsubscribeClosesAndWakesWaiter) {
  PositionHub hub;
  auto s = hub.Subscribe({});
  hub.Publish(Update(1));
  std::thread waiter([&] {
    PositionUpdate u;
    EXPECT_TRUE(s->Pop(&u, std::chrono::seconds(10)));   // the queued one
    EXPECT_FALSE(s->Pop(&u, std::chrono::seconds(30)));  // woken by Unsubscribe, not the timeout
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto t0 = std::chrono::steady_clock::now();
  hub.Unsubscribe(s);
  waiter.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
  EXPECT_TRUE(s->closed());
  EXPECT_EQ(hub.subscriber_count(), 0u);
  hub.Publish(Update(2));
  EXPECT_EQ(s->offered(), 1u);
  hub.Unsubscribe(s);  // twice is fine
}

TEST(PositionHub, OnReadyIsEdgeTriggered) {
  PositionHub hub;
  int calls = 0;
  auto s = hub.Subscribe({.capacity = 16, .on_ready = [&calls] { ++calls; }, .name = "cb"});
  hub.Publish(Update(1));
  hub.Publish(Update(2));
  EXPECT_EQ(calls, 1);
  PositionUpdate u;
  while (s->TryPop(&u)) {
  }
  hub.Publish(Update(3));
  EXPECT_EQ(calls, 2);
}

TEST(PositionHub, SubscriptionOutlivesHub) {
  std::shared_ptr<Subscription> s;
  {
    PositionHub hub;
    s = hub.Subscribe({});
    hub.Publish(Update(5));
  }
  EXPECT_TRUE(s->closed());
  PositionUpdate u;
  EXPECT_TRUE(s->TryPop(&u));
  EXPECT_FALSE(s->Pop(&u, std::chrono::seconds(30)));
}

// Subscribers come and go while two publishers run; every subscription's books balance and the
// global drop counter is the sum of the per-subscriber ones. Run under ASan/UBSan in CI.
TEST(PositionHub, ConcurrentSubscribeUnsubscribeWhilePublishing) {
  PositionHub hub;
  std::atomic<bool> stop{false};
  std::vector<std::thread> publishers;
  for (int p = 0; p < 2; ++p) {
    publishers.emplace_back([&hub, &stop, p] {
      int64_t t = p;
      while (!stop.load(std::memory_order_relaxed)) {
        hub.Publish(Update(t));
        t += 2;
      }
    });
  }
  std::mutex all_mu;
  std::vector<std::pair<std::shared_ptr<Subscription>, uint64_t>> all;  // subscription, popped
  std::vector<std::thread> churners;
  for (int c = 0; c < 3; ++c) {
    churners.emplace_back([&] {
      for (int i = 0; i < 200; ++i) {
        auto s = hub.Subscribe({.capacity = static_cast<size_t>(1 + i % 5), .on_ready = {}, .name = ""});
        uint64_t popped = 0;
        PositionUpdate u;
        for (int k = 0; k < 5; ++k) {
          if (s->Pop(&u, std::chrono::milliseconds(1))) ++popped;
        }
        hub.Unsubscribe(s);
        std::lock_guard lock(all_mu);
        all.emplace_back(s, popped);
      }
    });
  }
  for (auto& t : churners) t.join();
  stop = true;
  for (auto& t : publishers) t.join();

  ASSERT_EQ(all.size(), 600u);
  EXPECT_EQ(hub.subscriber_count(), 0u);
  uint64_t dropped_sum = 0;
  for (const auto& [s, popped] : all) {
    EXPECT_TRUE(s->closed());
    EXPECT_EQ(s->offered(), popped + s->dropped() + s->size());
    dropped_sum += s->dropped();
  }
  EXPECT_EQ(hub.dropped(), dropped_sum);
  EXPECT_GT(hub.published(), 0u);
}

TEST(PositionHubEvents, EventsReachEverySubscriberOnTheirOwnQueues) {
  PositionHub hub;
  auto a = hub.SubscribeEvents(2);
  auto b = hub.SubscribeEvents(8);
  SubscriptionOptions po;
  po.capacity = 4;
  auto positions = hub.Subscribe(po);
  for (int i = 0; i < 3; ++i) hub.PublishEvent(HubEvent{"rollout", "{\"n\":" + std::to_string(i) + "}"});
  HubEvent e;
  ASSERT_TRUE(a->TryPop(&e));
  EXPECT_EQ(e.json, "{\"n\":1}") << "the oldest was overwritten";
  EXPECT_EQ(a->dropped(), 1u);
  ASSERT_TRUE(b->Pop(&e, std::chrono::milliseconds(10)));
  EXPECT_EQ(e.topic, "rollout");
  EXPECT_EQ(e.json, "{\"n\":0}");
  EXPECT_EQ(positions->size(), 0u) << "events do not go to position subscribers";
  hub.UnsubscribeEvents(a);
  EXPECT_TRUE(a->closed());
  hub.PublishEvent(HubEvent{"rollout", "{}"});
  ASSERT_TRUE(a->TryPop(&e));  // what was queued before the unsubscribe
  EXPECT_FALSE(a->TryPop(&e));
  EXPECT_FALSE(a->Pop(&e, std::chrono::milliseconds(1)));
}

TEST(PositionUpdate, AddMeasurementCountsOverflow) {
  PositionUpdate u;
  AnchorMeasurementStatus m;
  for (size_t i = 0; i < kMaxUpdateMeasurements + 3; ++i) {
    m.anchor_device_id = i;
    EXPECT_EQ(u.AddMeasurement(m), i < kMaxUpdateMeasurements);
  }
  EXPECT_EQ(u.measurement_count, kMaxUpdateMeasurements);
  EXPECT_EQ(u.measurements_dropped, 3u);
  EXPECT_EQ(u.measurements[kMaxUpdateMeasurements - 1].anchor_device_id, kMaxUpdateMeasurements - 1);
  EXPECT_STREQ(CrossCheckStateName(CrossCheckState::kDiverged), "diverged");
}

}  // namespace
}  // namespace uwb
