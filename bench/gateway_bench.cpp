// gateway_bench: the numbers of issue 4 for the gateway core, over real loopback UDP with the
// in-process Gateway (daemon/ingest/gateway.h), the server EKF and one hub subscriber.
//   1. sustained ingest: 20 000 RangeReports/s x 5 ranges for 5 s from 200 tags (plus a flat-out run)
//   2. latency: kernel receive timestamp of the datagram -> subscriber Pop(), p50/p99/max, at half load
//   3. memory per tracked tag: sizeof of the per-tag state and RSS growth over 10 000 tracked tags
//   4. start-up: Gateway::Start() with 10 000 devices in the database
//   and after each run of 1./2.: whether the store thread's position history writer kept up
// Usage: gateway_bench [seconds=5]
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/protocol/protocol_init.h"
#include "daemon/estimation/server_estimator.h"
#include "daemon/hub/position_hub.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/store/store.h"
#include "tests/gateway/test_board.h"

namespace {

using namespace uwb;
using uwb::testing::TestBoard;
using Clock = std::chrono::steady_clock;

int64_t RealNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

long RssKiB() {
  std::ifstream in("/proc/self/statm");
  long pages = 0, rss = 0;
  in >> pages >> rss;
  return rss * (sysconf(_SC_PAGESIZE) / 1024);
}

std::string TempDir(const char* name) {
  std::string t = std::string("/tmp/") + name + "-XXXXXX";
  return ::mkdtemp(t.data());
}

const Vector3 kAnchors[5] = {{0.81, 3.63, 3.01}, {0.81, 6.38, 3.01}, {6.31, 7.66, 2.83}, {6.72, 3.65, 2.64},
                             {2.77, 0.07, 0.91}};

struct Site {
  std::string dir;
  KeyPair key;
  MetricsRegistry metrics;
  std::unique_ptr<PositionHub> hub;
  std::unique_ptr<Gateway> gateway;
  std::vector<std::unique_ptr<TestBoard>> tags;
  std::vector<uint16_t> anchor_addresses;
};

bool BuildSite(Site* s, int tags) {
  s->dir = TempDir("uwbd-bench");
  if (!GenerateKeyPair(&s->key).ok()) return false;
  s->hub = std::make_unique<PositionHub>(&s->metrics);
  GatewayOptions o;
  o.state_dir = s->dir;
  o.udp_port = 0;
  o.enroll = EnrollMode::kAuto;
  o.auto_approve_per_minute = 1'000'000;  // every simulated board at once
  o.auto_approve_max_total = 1'000'000;
  o.rate_limit = RateLimitOptions{1e7, 1e6, 1024};
  o.hello_rate_limit = RateLimitOptions{1e6, 1e6, 1024};
  s->gateway = std::make_unique<Gateway>(o, s->key, &s->metrics, s->hub.get());
  std::string error;
  if (!s->gateway->Start(&error)) {
    std::fprintf(stderr, "start: %s\n", error.c_str());
    return false;
  }
  for (int a = 0; a < 5; ++a) {
    TestBoard b(0xA000 + uint64_t(a), uint8_t(200 + a), s->key.public_key, s->gateway->udp_port());
    b.Send(b.HelloFrame(v1::ROLE_ANCHOR));
    v1::DownlinkMessage m;
    if (!b.ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 2000)) return false;
    s->anchor_addresses.push_back(uint16_t(m.welcome().short_address()));
    AnchorEdit e;
    e.id = "A" + std::to_string(a);
    e.x_m = kAnchors[a].x();
    e.y_m = kAnchors[a].y();
    e.z_m = kAnchors[a].z();
    e.device_id = std::optional<uint64_t>(0xA000 + uint64_t(a));
    if (!s->gateway->UpsertAnchor(e).get().ok()) return false;
  }
  for (int t = 0; t < tags; ++t) {
    auto b = std::make_unique<TestBoard>(0x7000 + uint64_t(t), uint8_t(t % 200), s->key.public_key,
                                         s->gateway->udp_port(), 1 + uint32_t(t));
    b->Send(b->HelloFrame(v1::ROLE_TAG));
    v1::DownlinkMessage m;
    if (!b->ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 2000)) return false;
    s->tags.push_back(std::move(b));
  }
  return true;
}

struct RunResult {
  double seconds = 0;
  uint64_t sent = 0;
  uint64_t published = 0;
  uint64_t received = 0;
  std::vector<double> latency_ms;
};

// Sends `rate` RangeReports/s (0 = flat out) for `seconds`, round-robin over the tags; a subscriber
// thread pops every update and records datagram -> subscriber latency.
RunResult Run(Site* s, double rate, double seconds) {
  RunResult r;
  auto sub = s->hub->Subscribe({1 << 16, nullptr, "bench"});
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> received{0};
  std::thread consumer([&] {
    PositionUpdate u;
    r.latency_ms.reserve(1 << 20);
    while (!stop || sub->size() > 0) {
      if (!sub->Pop(&u, std::chrono::milliseconds(20))) continue;
      r.latency_ms.push_back(double(RealNs() - u.t_ns) * 1e-6);
      ++received;
    }
  });
  const uint64_t published0 = s->hub->published();
  std::vector<std::vector<uint64_t>> t_board(s->tags.size(), std::vector<uint64_t>(1, 1'000'000'000));
  const auto t0 = Clock::now();
  const auto end = t0 + std::chrono::duration<double>(seconds);
  uint64_t i = 0;
  std::vector<std::pair<uint32_t, float>> ranges(5);
  while (Clock::now() < end) {
    if (rate > 0) {
      const auto due = t0 + std::chrono::duration<double>(double(i) / rate);
      while (Clock::now() < due) {}
    } else if (i % 64 == 0) {
      // Flat out, but never more than ~4096 datagrams ahead of the gateway (socket buffers).
      while (i - (s->hub->published() - published0) > 4096 && Clock::now() < end) std::this_thread::yield();
    }
    const size_t k = i % s->tags.size();
    TestBoard& tag = *s->tags[k];
    const uint64_t board_ns = (t_board[k][0] += 10'000'000);
    const Vector3 truth(3 + 0.001 * double(k % 100), 4, 1);
    for (int a = 0; a < 5; ++a) ranges[size_t(a)] = {s->anchor_addresses[size_t(a)], float((kAnchors[a] - truth).norm())};
    tag.Send(tag.SealedFrame(TestBoard::RangeUplink(uint32_t(i), board_ns, ranges)));
    ++i;
  }
  const auto sent_end = Clock::now();
  const auto deadline = sent_end + std::chrono::seconds(2);
  while (s->hub->published() - published0 < i && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  r.seconds = std::chrono::duration<double>(sent_end - t0).count();
  stop = true;
  consumer.join();
  s->hub->Unsubscribe(sub);
  r.sent = i;
  r.published = s->hub->published() - published0;
  r.received = received;
  std::sort(r.latency_ms.begin(), r.latency_ms.end());
  return r;
}

double Pct(const std::vector<double>& v, double p) {
  if (v.empty()) return NAN;
  return v[std::min(v.size() - 1, size_t(p * double(v.size())))];
}

void Print(const char* name, const RunResult& r) {
  std::printf("%-28s sent %7llu reports in %.2f s = %8.0f reports/s = %9.0f ranges/s; processed %.2f %%; "
              "latency p50 %.3f ms p99 %.3f ms max %.3f ms\n",
              name, static_cast<unsigned long long>(r.sent), r.seconds, double(r.published) / r.seconds,
              5.0 * double(r.published) / r.seconds, 100.0 * double(r.published) / double(std::max<uint64_t>(r.sent, 1)),
              Pct(r.latency_ms, 0.5), Pct(r.latency_ms, 0.99), r.latency_ms.empty() ? NAN : r.latency_ms.back());
}

// The position history writer: how long after a run the store thread has written everything the
// gateway handed it (a probe queued behind the last batch), and how much it holds or dropped.
void HistoryProbe(Site* s, const RunResult& r) {
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // > one batch period: the last batch is queued
  struct Out {
    size_t buffered = 0;
    uint64_t dropped = 0;
    size_t tag0 = 0;
  };
  auto p = std::make_shared<std::promise<Out>>();
  auto f = p->get_future();
  const auto t0 = Clock::now();
  s->gateway->RunOnStore([p](Store& st) {
    Out o;
    o.buffered = st.buffered_positions();
    o.dropped = st.dropped_positions();
    auto q = st.QueryPositions(0x7000, 0, INT64_MAX, 1u << 30, PositionSource::kServer);
    if (q.ok()) o.tag0 = q->size();
    p->set_value(o);
  });
  if (f.wait_for(std::chrono::seconds(60)) != std::future_status::ready) {
    std::printf("  history: store thread did not catch up within 60 s\n");
    return;
  }
  const Out o = f.get();
  std::printf("  history: store thread caught up %.0f ms after the last batch; buffered %zu, dropped %llu; "
              "tag 0x7000: %zu server samples in the file (it got %llu reports this run)\n",
              std::chrono::duration<double, std::milli>(Clock::now() - t0).count(), o.buffered,
              static_cast<unsigned long long>(o.dropped), o.tag0,
              static_cast<unsigned long long>(r.sent / s->tags.size()));
}

void MemoryPerTag() {
  ServerEstimator est;
  std::vector<EstimatorAnchor> anchors;
  for (int a = 0; a < 5; ++a) anchors.push_back({uint16_t(a + 1), uint64_t(a), kAnchors[a], 0});
  est.SetAnchors(anchors);
  PositionUpdate u;
  std::vector<ServerRange> ranges(5);
  const long before = RssKiB();
  constexpr int kTags = 10000;
  for (int t = 0; t < kTags; ++t) {
    for (int a = 0; a < 5; ++a) ranges[size_t(a)] = {uint16_t(a + 1), Scalar((kAnchors[a] - Vector3(3, 4, 1)).norm()), 0};
    est.OnRanges(uint64_t(t), 1000, 1000, ranges, &u);
  }
  const long after = RssKiB();
  std::printf("memory per tracked tag: sizeof(TagTracker) %zu B, per-tag estimator state %zu B, RSS growth over "
              "%d tags %.0f B/tag (incl. hash map)\n",
              sizeof(TagTracker), ServerEstimator::tag_state_bytes(), kTags, double(after - before) * 1024.0 / kTags);
}

void StartupWith10kDevices() {
  const std::string dir = TempDir("uwbd-bench-start");
  {
    auto store = Store::Open(dir + "/uwbd.db");
    if (!store.ok()) return;
    std::vector<DeviceHello> hellos(10000);
    for (size_t i = 0; i < hellos.size(); ++i) {
      hellos[i].device_id = 0x100000 + i;
      hellos[i].public_key.fill(uint8_t(i));
      hellos[i].public_key[0] = uint8_t(i >> 8);
      hellos[i].firmware_version = "1.0.0";
      hellos[i].role = DeviceRole::kTag;
    }
    // A failed setup would time something else: report it and skip the measurement.
    if (auto up = (*store)->UpsertDevicesPending(hellos); !up.ok()) {
      std::printf("start-up bench skipped: %s\n", up.status().ToString().c_str());
      return;
    }
    const auto t0 = Clock::now();
    for (size_t i = 0; i < 1000; ++i) {
      if (auto a = (*store)->ApproveDevice(hellos[i].device_id, uint16_t(i + 1), DeviceRole::kTag); !a.ok()) {
        std::printf("start-up bench skipped: %s\n", a.status().ToString().c_str());
        return;
      }
    }
    std::printf("(setup: 1000 durable approvals in %.2f s)\n", std::chrono::duration<double>(Clock::now() - t0).count());
  }
  KeyPair key;
  if (!GenerateKeyPair(&key).ok()) return;
  MetricsRegistry metrics;
  PositionHub hub(&metrics);
  GatewayOptions o;
  o.state_dir = dir;
  o.udp_port = 0;
  Gateway g(o, key, &metrics, &hub);
  std::string error;
  const auto t0 = Clock::now();
  const bool ok = g.Start(&error);
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  std::printf("start-up with 10 000 devices (1000 approved) in the database: %s in %.1f ms\n", ok ? "ready" : error.c_str(), ms);
  g.Stop();
  std::filesystem::remove_all(dir);
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 5.0;
  if (!ProtocolInit().ok()) return 1;
  Site site;
  if (!BuildSite(&site, 200)) {
    std::fprintf(stderr, "site setup failed\n");
    return 1;
  }
  std::printf("site: 5 anchors, %zu tags, loopback UDP port %u\n", site.tags.size(), site.gateway->udp_port());
  for (auto [name, rate] : {std::pair{"sustained 20k reports/s", 20000.0}, {"half load 10k reports/s", 10000.0},
                             {"flat out", 0.0}}) {
    const RunResult r = Run(&site, rate, seconds);
    Print(name, r);
    HistoryProbe(&site, r);
  }
  std::printf("drops: rate_limited %llu, replayed %llu, auth_failed %llu\n",
              static_cast<unsigned long long>(site.gateway->dropped(DropReason::kRateLimited)),
              static_cast<unsigned long long>(site.gateway->dropped(DropReason::kReplayed)),
              static_cast<unsigned long long>(site.gateway->dropped(DropReason::kAuthFailed)));
  site.gateway->Stop();
  std::filesystem::remove_all(site.dir);
  MemoryPerTag();
  StartupWith10kDevices();
  return 0;
}
