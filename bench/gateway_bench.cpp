// gateway_bench: the numbers of issue 4 for the gateway core, over real loopback UDP with the
// in-process Gateway (daemon/ingest/gateway.h), the server EKF and one hub subscriber.
//   1. sustained ingest: 20 000 RangeReports/s x 5 ranges for 5 s from 200 tags (plus a flat-out run)
//   2. latency: kernel receive timestamp of the datagram -> subscriber Pop(), p50/p99/max, at half load
//   3. memory per tracked tag: sizeof of the per-tag state and RSS growth over 10 000 tracked tags
//   4. start-up: Gateway::Start() with 10 000 devices in the database
//   6. the server estimator alone (sliding-window estimator per tag): ranges/s on one core
//   and after each run of 1./2.: whether the store thread's position history writer kept up
//   5. the floor: the same flat-out traffic (same boards, sockets, datagrams) into a bare loop that only
//      receives (recvmmsg batches), opens and parses (bench/bare_ingest_loop.h), and the gateway's
//      flat-out rate as a fraction of it
//   7. with --mqtt (issue 16): the MQTT publisher (daemon/mqtt) on the same hub against a real mosquitto
//      (bench/mqtt_bench_util.h): pre-sealed flat-out ingest with MQTT off / on / off in one run, and
//      datagram -> MQTT consumer on_message latency at half load
// Usage: gateway_bench [seconds=5] [--mqtt [--mqtt-nice N]] [--sleep-pacing]
//   N: the publisher thread's nice, default 10; --sleep-pacing: the paced sender sleeps, not spins
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <memory>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "bench/bare_ingest_loop.h"
#include "bench/mqtt_bench_util.h"
#include "daemon/mqtt/mqtt_payload.h"
#include "daemon/mqtt/mqtt_publisher.h"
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

double ThreadCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double ProcessCpuS() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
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
  if (const Status st = s->gateway->Start(); !st.ok()) {
    std::fprintf(stderr, "start: %s\n", st.ToString().c_str());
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

// The i-th report of a run (round-robin over the tags; each tag's board time advancing 10 ms per
// report from `t_board`), sealed by its tag. Returns the tag.
TestBoard& NextReport(Site* s, uint64_t i, std::vector<uint64_t>& t_board, std::vector<uint8_t>* datagram) {
  std::vector<std::pair<uint32_t, float>> ranges(5);
  const size_t k = i % s->tags.size();
  TestBoard& tag = *s->tags[k];
  const uint64_t board_ns = (t_board[k] += 10'000'000);
  const Vector3 truth(3 + 0.001 * double(k % 100), 4, 1);
  for (int a = 0; a < 5; ++a) ranges[size_t(a)] = {s->anchor_addresses[size_t(a)], float((kAnchors[a] - truth).norm())};
  *datagram = tag.SealedFrame(TestBoard::RangeUplink(uint32_t(i), board_ns, ranges));
  return tag;
}

// --sleep-pacing: paced sending sleeps until each datagram is due instead of spinning (the spinning
// sender keeps one of the cores busy at the bench's priority, competing with the threads measured).
bool g_sleep_pacing = false;

// Datagrams sealed before the clock starts, so that flat-out sending is only sendto() and the
// receiver, not the sealing, sets the pace: the reports NextReport() makes, in order.
struct PreSealed {
  std::vector<uint8_t> bytes;    // datagram i is bytes[end[i - 1], end[i])
  std::vector<size_t> end;
  std::vector<uint32_t> tag;     // index into Site::tags
};

PreSealed PreSeal(Site* s, uint64_t count) {
  PreSealed p;
  p.end.reserve(count);
  p.tag.reserve(count);
  std::vector<uint64_t> t_board(s->tags.size(), 1'000'000'000);
  std::vector<uint8_t> d;
  for (uint64_t i = 0; i < count; ++i) {
    (void)NextReport(s, i, t_board, &d);
    p.bytes.insert(p.bytes.end(), d.begin(), d.end());
    p.end.push_back(p.bytes.size());
    p.tag.push_back(uint32_t(i % s->tags.size()));
  }
  return p;
}

// Sends for `seconds`, each datagram through `send(tag, bytes, size)`: `rate` RangeReports/s
// sealed while sending, or (rate 0) flat out, but never more than ~4096 datagrams ahead of
// `processed()` (the socket buffers): sealed while sending, or the `pre` datagrams (until they run
// out). Returns the reports sent; *seconds_taken the sending time, *held_back how often flat-out
// sending had to wait for the receiver (0: the sender, not the receiver, set the pace), *cpu_s the
// sending thread's CPU time.
template <typename Send, typename Processed>
uint64_t SendReports(Site* s, double rate, double seconds, const PreSealed* pre, Send send, Processed processed,
                     double* seconds_taken, uint64_t* held_back, double* cpu_s) {
  std::vector<uint64_t> t_board(s->tags.size(), 1'000'000'000);
  std::vector<uint8_t> d;
  const double cpu0 = ThreadCpuS();
  const auto t0 = Clock::now();
  const auto end = t0 + std::chrono::duration<double>(seconds);
  uint64_t i = 0;
  while (Clock::now() < end && (pre == nullptr || i < pre->end.size())) {
    if (rate > 0) {
      const auto due = t0 + std::chrono::duration<double>(double(i) / rate);
      if (g_sleep_pacing) std::this_thread::sleep_until(due);
      while (Clock::now() < due) {}
    } else if (i % 64 == 0 && i - processed() > 4096) {
      ++*held_back;
      while (i - processed() > 4096 && Clock::now() < end) std::this_thread::yield();
    }
    if (pre != nullptr) {
      const size_t from = i == 0 ? 0 : pre->end[i - 1];
      send(*s->tags[pre->tag[i]], pre->bytes.data() + from, pre->end[i] - from);
    } else {
      TestBoard& tag = NextReport(s, i, t_board, &d);
      send(tag, d.data(), d.size());
    }
    ++i;
  }
  *seconds_taken = std::chrono::duration<double>(Clock::now() - t0).count();
  *cpu_s = ThreadCpuS() - cpu0;
  return i;
}

struct RunResult {
  double seconds = 0;
  uint64_t sent = 0;
  uint64_t published = 0;  // gateway: position updates published; bare loop: Uplinks parsed
  uint64_t received = 0;
  uint64_t held_back = 0;  // flat out: times the sender waited for the receiver
  // Process CPU time over the run minus the sender's and the bench subscriber's threads: what the
  // receiving side (gateway: all its threads; bare loop: its one thread) spent.
  double receiver_cpu_s = 0;
  std::vector<double> latency_ms;
};

// Sends `rate` RangeReports/s (0 = flat out; `pre`: those datagrams) for `seconds` to the gateway; a
// subscriber thread pops every update and records datagram -> subscriber latency.
RunResult Run(Site* s, double rate, double seconds, const PreSealed* pre = nullptr) {
  RunResult r;
  auto sub = s->hub->Subscribe({1 << 16, nullptr, "bench"});
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> received{0};
  double consumer_cpu_s = 0;
  const double process_cpu0 = ProcessCpuS();
  std::thread consumer([&] {
    const double cpu0 = ThreadCpuS();
    PositionUpdate u;
    r.latency_ms.reserve(1 << 20);
    while (!stop || sub->size() > 0) {
      if (!sub->Pop(&u, std::chrono::milliseconds(20))) continue;
      r.latency_ms.push_back(double(RealNs() - u.t_ns) * 1e-6);
      ++received;
    }
    consumer_cpu_s = ThreadCpuS() - cpu0;
  });
  const uint64_t published0 = s->hub->published();
  const auto send = [](TestBoard& tag, const uint8_t* d, size_t n) { tag.Send(std::vector<uint8_t>(d, d + n)); };
  double sender_cpu_s = 0;
  const uint64_t i = SendReports(s, rate, seconds, pre, send, [&] { return s->hub->published() - published0; },
                                 &r.seconds, &r.held_back, &sender_cpu_s);
  const auto deadline = Clock::now() + std::chrono::seconds(2);
  while (s->hub->published() - published0 < i && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  stop = true;
  consumer.join();
  r.receiver_cpu_s = ProcessCpuS() - process_cpu0 - sender_cpu_s - consumer_cpu_s;
  s->hub->Unsubscribe(sub);
  r.sent = i;
  r.published = s->hub->published() - published0;
  r.received = received;
  std::sort(r.latency_ms.begin(), r.latency_ms.end());
  return r;
}

// The `pre` datagrams, flat out from the same boards (their sockets; their sessions' keys open them)
// into a BareIngestLoop instead of the gateway.
RunResult RunBare(Site* s, double seconds, const PreSealed& pre) {
  RunResult r;
  BareIngestLoop loop;
  if (const Status st = loop.Open("127.0.0.1"); !st.ok()) {
    std::fprintf(stderr, "bare loop: %s\n", st.ToString().c_str());
    return r;
  }
  for (const auto& t : s->tags) loop.AddDevice(t->device_id(), t->session_keys().tx);
  const double process_cpu0 = ProcessCpuS();
  loop.Start();
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(loop.port());
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const auto send = [&](TestBoard& tag, const uint8_t* d, size_t n) {
    (void)::sendto(tag.fd(), d, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  };
  const auto handled = [&] { return loop.parsed() + loop.rejected(); };
  double sender_cpu_s = 0;
  r.sent = SendReports(s, 0.0, seconds, &pre, send, handled, &r.seconds, &r.held_back, &sender_cpu_s);
  const auto deadline = Clock::now() + std::chrono::seconds(2);
  while (handled() < r.sent && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  loop.Stop();
  r.receiver_cpu_s = ProcessCpuS() - process_cpu0 - sender_cpu_s;
  r.published = loop.parsed();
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

void PrintBare(const char* name, const RunResult& r) {
  std::printf("%-28s sent %7llu reports in %.2f s = %8.0f reports/s = %9.0f ranges/s; parsed %.2f %%\n", name,
              static_cast<unsigned long long>(r.sent), r.seconds, double(r.published) / r.seconds,
              5.0 * double(r.published) / r.seconds, 100.0 * double(r.published) / double(std::max<uint64_t>(r.sent, 1)));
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
  std::printf("memory per tracked tag: sizeof(TagTracker) (the tag's EKF) %zu B, sizeof(WindowTracker) %zu B, "
              "per-tag server estimator state %zu B, RSS growth over %d tags %.0f B/tag (incl. hash map)\n",
              sizeof(TagTracker), sizeof(WindowTracker), ServerEstimator::tag_state_bytes(), kTags,
              double(after - before) * 1024.0 / kTags);
}

// The server estimator alone (the sliding-window estimator per tag, as TagTracking runs it on the
// gateway's one core thread): 200 tags, each report 5 ranges at `rate_hz` reports/s per tag of
// board time (10 Hz: every report opens a window state and costs a full window solve; 100 Hz: one in
// ten does, the others update the head), a slowly walking tag with +-5 cm noise. CPU time of this
// thread -> ranges/s on one core.
void WindowEstimatorThroughput(double seconds, double rate_hz) {
  ServerEstimator est;
  std::vector<EstimatorAnchor> anchors;
  for (int a = 0; a < 5; ++a) anchors.push_back({uint16_t(a + 1), uint64_t(a), kAnchors[a], 0});
  est.SetAnchors(anchors);
  PositionUpdate u;
  std::vector<ServerRange> ranges(5);
  constexpr int kTags = 200;
  uint64_t reports = 0;
  uint32_t noise = 12345;
  const auto next_noise = [&noise] {
    noise = noise * 1664525u + 1013904223u;
    return (double(noise >> 8) / double(1u << 24) - 0.5) * 0.1;  // uniform +-5 cm
  };
  const double cpu0 = ThreadCpuS();
  int64_t board_ns = 1'000'000'000;
  while (ThreadCpuS() - cpu0 < seconds) {
    board_ns += int64_t(1e9 / rate_hz);
    for (int t = 0; t < kTags; ++t) {
      const double s = double(board_ns) * 1e-9 * 0.5;
      const Vector3 truth(3 + std::cos(s + t) * 1.5, 4 + std::sin(s + t) * 1.5, 1);
      for (int a = 0; a < 5; ++a) {
        ranges[size_t(a)] = {uint16_t(a + 1), Scalar((kAnchors[a] - truth).norm() + next_noise()), Scalar(NAN)};
      }
      est.OnRanges(uint64_t(t), board_ns, board_ns, ranges, &u);
      ++reports;
    }
  }
  const double cpu = ThreadCpuS() - cpu0;
  std::printf("window estimator at %.0f Hz per tag: %llu reports (%d tags, 5 ranges each) in %.2f s CPU = %.0f "
              "ranges/s on one core (%.1f us per report); bytes per tracked tag: %zu (WindowTracker %zu B, limit %zu B)\n",
              rate_hz, static_cast<unsigned long long>(reports), kTags, cpu, 5.0 * double(reports) / cpu,
              1e6 * cpu / double(reports), ServerEstimator::tag_state_bytes(), sizeof(WindowTracker),
              kWindowBytesLimit);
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
  const auto t0 = Clock::now();
  const Status started = g.Start();
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  std::printf("start-up with 10 000 devices (1000 approved) in the database: %s in %.1f ms\n",
              started.ok() ? "ready" : started.ToString().c_str(), ms);
  g.Stop();
  std::filesystem::remove_all(dir);
}

}  // namespace

// CPU seconds (user + system) of /proc/<path>/stat; NAN if unreadable.
double StatCpuS(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return NAN;
  const size_t close = line.rfind(')');  // comm may hold spaces
  if (close == std::string::npos) return NAN;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return double(utime + stime) / double(sysconf(_SC_CLK_TCK));
}

// /proc/self/task/<tid>/stat of this process's thread named `name` ("" if none).
std::string ThreadStatPath(const std::string& name) {
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(e.path() / "comm");
    std::string c;
    if (std::getline(comm, c) && c == name) return (e.path() / "stat").string();
  }
  return "";
}

// One position update as the MQTT thread handed it on (MqttPublisher::SetPublishTrace).
struct MqttTrace {
  uint64_t tag = 0;
  int64_t t_ns = 0;       // the datagram's kernel receive time
  int64_t popped_ns = 0;  // taken from the publisher's hub ring
  int64_t handed_ns = 0;  // mosquitto_publish returned (written to the socket)
};

void PrintLeg(const char* name, std::vector<double> v) {
  std::sort(v.begin(), v.end());
  std::printf("  %-44s p50 %8.3f  p95 %8.3f  p99 %8.3f  max %8.3f ms  (n %zu)\n", name, Pct(v, 0.5), Pct(v, 0.95),
              Pct(v, 0.99), v.empty() ? NAN : v.back(), v.size());
}

// The half-load run leg by leg: datagram -> hub subscriber (the bench's own subscriber), and for each
// message the consumer got, joined with the publisher's stamps by (topic, t_ns): datagram -> MQTT
// thread dequeue -> mosquitto_publish returned -> consumer on_message (loopback TCP, broker, consumer).
void PrintMqttLegs(const RunResult& half, const std::vector<MqttTrace>& traces,
                   const std::vector<bench::BenchConsumer::Seen>& seen, const std::string& prefix) {
  std::unordered_map<int64_t, const MqttTrace*> by_t;
  by_t.reserve(traces.size());
  for (const MqttTrace& t : traces) by_t[t.t_ns] = &t;
  std::vector<double> to_pop, pop_to_handed, handed_to_msg, total;
  size_t unmatched = 0;
  for (const auto& m : seen) {
    const auto it = by_t.find(m.t_ns);
    if (it == by_t.end() || NativePositionTopic(prefix, it->second->tag) != m.topic) {
      ++unmatched;
      continue;
    }
    const MqttTrace& t = *it->second;
    to_pop.push_back(double(t.popped_ns - t.t_ns) * 1e-6);
    pop_to_handed.push_back(double(t.handed_ns - t.popped_ns) * 1e-6);
    handed_to_msg.push_back(double(m.at_ns - t.handed_ns) * 1e-6);
    total.push_back(double(m.at_ns - t.t_ns) * 1e-6);
  }
  std::printf("mqtt half load, per leg (%zu messages joined, %zu not):\n", total.size(), unmatched);
  PrintLeg("datagram -> hub subscriber (bench's own)", half.latency_ms);
  PrintLeg("datagram -> MQTT thread dequeue", to_pop);
  PrintLeg("dequeue -> mosquitto_publish returned", pop_to_handed);
  PrintLeg("mosquitto_publish -> consumer on_message", handed_to_msg);
  PrintLeg("datagram -> consumer on_message", total);
}

// 7.: ingest flat out with MQTT off / on / off; then datagram -> on_message at half load.
int MqttRuns(Site* s, double seconds, int thread_nice) {
  bench::BenchBroker broker;
  if (!broker.Start()) {
    std::fprintf(stderr, "mqtt: cannot start /usr/sbin/mosquitto\n");
    return 1;
  }
  bench::BenchConsumer consumer;
  if (!consumer.Start(broker.port(), "uwb/bench/tags/+/position")) {
    std::fprintf(stderr, "mqtt: consumer cannot connect\n");
    return 1;
  }
  MqttOptions o;
  o.url = "mqtt://127.0.0.1:" + std::to_string(broker.port());
  o.host = "127.0.0.1";
  o.port = broker.port();
  o.client_id = "gateway-bench";
  o.site = "bench";
  o.prefix = "uwb/bench";
  o.version = "bench";
  o.thread_nice = thread_nice;
  std::printf("mqtt: publisher thread nice %d (mqtt_thread_nice)\n", thread_nice);
  const uint64_t pre_count = uint64_t(120000.0 * seconds);
  auto flat = [&](const char* name) {
    const PreSealed pre = PreSeal(s, pre_count);
    const RunResult r = Run(s, 0.0, seconds, &pre);
    Print(name, r);
    return r.seconds > 0 ? double(r.published) / r.seconds : 0.0;
  };
  const double off1 = flat("mqtt off, flat out");
  auto publisher = std::make_unique<MqttPublisher>(o, s->hub.get(), nullptr);
  // Per-leg stamps of the half-load run (the MQTT thread writes, read after it).
  std::atomic<bool> tracing{false};
  std::vector<MqttTrace> traces;
  traces.reserve(size_t(20000.0 * seconds));
  publisher->SetPublishTrace([&](const PositionUpdate& u, int64_t popped_ns, int64_t handed_ns) {
    if (tracing.load(std::memory_order_relaxed) && traces.size() < traces.capacity()) {
      traces.push_back({u.tag_device_id, u.t_ns, popped_ns, handed_ns});
    }
  });
  if (!publisher->Start().ok()) return 1;
  for (int i = 0; i < 100 && publisher->state() != MqttState::kConnected; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const uint64_t rx0 = consumer.received(), pub0 = publisher->published(), drop0 = publisher->dropped();
  const double on = flat("mqtt on, flat out");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::printf("mqtt on, flat out: published %llu, dropped %llu (queue full / broker slow, counted), consumer got %llu\n",
              static_cast<unsigned long long>(publisher->published() - pub0),
              static_cast<unsigned long long>(publisher->dropped() - drop0),
              static_cast<unsigned long long>(consumer.received() - rx0));
  // The flat-out run leaves messages in the broker and the consumer's socket: let them arrive before
  // the half-load run, or their delivery would be counted as half-load latency.
  const auto drain0 = std::chrono::steady_clock::now();
  for (uint64_t last = consumer.received();;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const uint64_t now_rx = consumer.received();
    if ((now_rx == last && now_rx - rx0 >= publisher->published() - pub0) ||
        std::chrono::steady_clock::now() - drain0 > std::chrono::seconds(30)) break;
    last = now_rx;
  }
  std::printf("mqtt: flat-out backlog delivered %.1f s after the run (consumer got %llu of %llu published)\n",
              0.5 + std::chrono::duration<double>(std::chrono::steady_clock::now() - drain0).count(),
              static_cast<unsigned long long>(consumer.received() - rx0),
              static_cast<unsigned long long>(publisher->published() - pub0));
  consumer.ClearLatencies();
  const uint64_t half_pub0 = publisher->published(), half_drop0 = publisher->dropped();
  const std::string mqtt_stat = ThreadStatPath("uwbd-mqtt");
  const std::string broker_stat = "/proc/" + std::to_string(broker.pid()) + "/stat";
  const double mqtt_cpu0 = StatCpuS(mqtt_stat), broker_cpu0 = StatCpuS(broker_stat);
  tracing = true;
  consumer.Record(true);
  const RunResult half = Run(s, 10000.0, seconds);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  consumer.Record(false);
  tracing = false;
  const double mqtt_cpu = StatCpuS(mqtt_stat) - mqtt_cpu0, broker_cpu = StatCpuS(broker_stat) - broker_cpu0;
  const std::vector<double> lat = consumer.Latencies();
  std::printf("mqtt on, half load 10k reports/s: %zu messages (published %llu, dropped %llu); datagram -> on_message "
              "latency p50 %.3f ms p99 %.3f ms max %.3f ms (datagram -> hub subscriber p99 %.3f ms)\n",
              lat.size(), static_cast<unsigned long long>(publisher->published() - half_pub0),
              static_cast<unsigned long long>(publisher->dropped() - half_drop0), bench::MqttPct(lat, 0.5),
              bench::MqttPct(lat, 0.99), lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end()),
              Pct(half.latency_ms, 0.99));
  PrintMqttLegs(half, traces, consumer.SeenMessages(), o.prefix);
  const double half_published = double(std::max<uint64_t>(publisher->published() - half_pub0, 1));
  std::printf("mqtt half load CPU: publisher thread %.2f s (%.1f us per message), broker %.2f s (%.1f us per message)\n",
              mqtt_cpu, 1e6 * mqtt_cpu / half_published, broker_cpu, 1e6 * broker_cpu / half_published);
  publisher->Stop();
  const double off2 = flat("mqtt off again, flat out");
  const double off = 0.5 * (off1 + off2);
  std::printf("ingest flat out with MQTT on / off (mean of the two off runs) = %.3f (%.0f vs %.0f reports/s)\n",
              off > 0 ? on / off : NAN, on, off);
  return 0;
}

int main(int argc, char** argv) {
  double seconds = 5.0;
  bool mqtt = false;
  int mqtt_nice = MqttOptions{}.thread_nice;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--mqtt") mqtt = true;
    else if (std::string(argv[i]) == "--mqtt-nice" && i + 1 < argc) mqtt_nice = std::atoi(argv[++i]);
    else if (std::string(argv[i]) == "--sleep-pacing") g_sleep_pacing = true;
    else seconds = std::atof(argv[i]);
  }
  if (!ProtocolInit().ok()) return 1;
  Site site;
  if (!BuildSite(&site, 200)) {
    std::fprintf(stderr, "site setup failed\n");
    return 1;
  }
  std::printf("site: 5 anchors, %zu tags, loopback UDP port %u; paced sending %s\n", site.tags.size(),
              site.gateway->udp_port(), g_sleep_pacing ? "sleeps (--sleep-pacing)" : "spins");
  if (mqtt) {
    const int rc = MqttRuns(&site, seconds, mqtt_nice);
    site.gateway->Stop();
    return rc;
  }
  for (auto [name, rate] : {std::pair{"sustained 20k reports/s", 20000.0}, {"half load 10k reports/s", 10000.0},
                             {"flat out", 0.0}}) {
    const RunResult r = Run(&site, rate, seconds);
    Print(name, r);
    HistoryProbe(&site, r);
  }
  // The floor: pre-sealed datagrams flat out into the gateway, then (sealed anew: the counters move
  // on) into the bare loop. Enough for `seconds` at 120k reports/s.
  const uint64_t pre_count = uint64_t(120000.0 * seconds);
  RunResult gw;
  {
    const PreSealed pre = PreSeal(&site, pre_count);
    gw = Run(&site, 0.0, seconds, &pre);
  }
  Print("flat out, pre-sealed", gw);
  HistoryProbe(&site, gw);
  RunResult bare;
  {
    const PreSealed pre = PreSeal(&site, pre_count);
    bare = RunBare(&site, seconds, pre);
  }
  PrintBare("bare loop, pre-sealed", bare);
  const double gw_rate = gw.seconds > 0 ? double(gw.published) / gw.seconds : 0.0;
  const double bare_rate = bare.seconds > 0 ? double(bare.published) / bare.seconds : 0.0;
  std::printf("gateway / bare loop = %.2f (pre-sealed flat out: gateway %.0f reports/s, recvmmsg + open + parse "
              "%.0f reports/s; sender held back by the receiver: gateway %llu x, bare loop %llu x)\n",
              bare_rate > 0 ? gw_rate / bare_rate : NAN, gw_rate, bare_rate,
              static_cast<unsigned long long>(gw.held_back), static_cast<unsigned long long>(bare.held_back));
  // Receiver CPU per report: what each side could do with one core to itself, whoever set the pace.
  const double gw_us = gw.published ? 1e6 * gw.receiver_cpu_s / double(gw.published) : NAN;
  const double bare_us = bare.published ? 1e6 * bare.receiver_cpu_s / double(bare.published) : NAN;
  std::printf("receiver CPU per report: gateway %.2f us (all its threads), bare loop %.2f us; "
              "gateway / bare loop by CPU = %.2f\n",
              gw_us, bare_us, bare_us / gw_us);
  std::printf("drops: rate_limited %llu, replayed %llu, auth_failed %llu\n",
              static_cast<unsigned long long>(site.gateway->dropped(DropReason::kRateLimited)),
              static_cast<unsigned long long>(site.gateway->dropped(DropReason::kReplayed)),
              static_cast<unsigned long long>(site.gateway->dropped(DropReason::kAuthFailed)));
  site.gateway->Stop();
  std::filesystem::remove_all(site.dir);
  MemoryPerTag();
  WindowEstimatorThroughput(seconds, 10.0);
  WindowEstimatorThroughput(seconds, 100.0);
  StartupWith10kDevices();
  return 0;
}
