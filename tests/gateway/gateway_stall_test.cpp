// In-process Gateway over real loopback UDP: a stalled hub subscriber loses its oldest updates
// (counted) and does not slow ingest; a live subscriber next to it receives every update.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "core/protocol/protocol_init.h"
#include "daemon/hub/position_hub.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"
#include "tests/gateway/gateway_rig.h"
#include "tests/gateway/test_board.h"

namespace uwb::testing {
namespace {

TEST(GatewayStall, StalledSubscriberDoesNotSlowIngest) {
  GatewayRig rig("uwbd-stall");
  rig.options.rate_limit = RateLimitOptions{1e6, 1e5, 1024};
  Gateway g(rig.options, rig.key, &rig.metrics, &rig.hub);
  const Status started = g.Start();
  ASSERT_TRUE(started.ok()) << started.ToString();

  auto stalled = rig.hub.Subscribe({16, nullptr, "stalled"});
  std::atomic<uint64_t> live_count{0};
  std::atomic<bool> stop{false};
  auto live = rig.hub.Subscribe({4096, nullptr, "live"});
  std::thread consumer([&] {
    PositionUpdate u;
    while (!stop) {
      if (live->Pop(&u, std::chrono::milliseconds(50))) ++live_count;
    }
  });

  TestBoard tag(0x77, 3, rig.key.public_key, g.udp_port());
  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  v1::DownlinkMessage m;
  ASSERT_TRUE(tag.ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 2000));

  constexpr int kReports = 20000;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kReports; ++i) {
    ASSERT_TRUE(tag.Send(tag.SealedFrame(TestBoard::RangeUplink(uint32_t(i), uint64_t(i) * 1'000'000,
                                                                {{1, 2.f}, {2, 3.f}, {3, 4.f}, {4, 5.f}, {5, 6.f}}))));
    // Pace to what loopback socket buffers absorb (the gateway is not the bottleneck here).
    if (i % 256 == 255) {
      const auto pace_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      while (rig.hub.published() + 512 < uint64_t(i) && std::chrono::steady_clock::now() < pace_deadline) {
        std::this_thread::sleep_for(std::chrono::microseconds(100));
      }
    }
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (rig.hub.published() < uint64_t(kReports) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(rig.hub.published(), uint64_t(kReports));
  EXPECT_GE(stalled->dropped(), uint64_t(kReports - 16));
  EXPECT_EQ(stalled->size(), 16u);
  const auto live_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (live_count < uint64_t(kReports) && std::chrono::steady_clock::now() < live_deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(live_count.load(), uint64_t(kReports));
  EXPECT_EQ(live->dropped(), 0u);
  EXPECT_EQ(g.dropped(DropReason::kRateLimited), 0u);
  std::printf("%d reports through a stalled + a live subscriber in %.2f s (%.0f/s), stalled dropped %llu\n",
              kReports, s, kReports / s, static_cast<unsigned long long>(stalled->dropped()));
  stop = true;
  consumer.join();
  g.Stop();
}

}  // namespace
}  // namespace uwb::testing
