// MqttPublisher's socket behaviour against a minimal MQTT 3.1.1 listener in the test (no mosquitto):
// it accepts one client, answers CONNECT with CONNACK and PUBLISH QoS 1 with PUBACK, parses every
// packet, and reads the kernel's count of TCP segments it received (TCP_INFO tcpi_segs_in).
//   - A burst of position updates queued behind a busy thread leaves in far fewer TCP segments than messages
//     (one corked batch per wake-up, not one segment per message: the datagram -> on_message latency
//     under load, docs/mqtt.md). Fails on a publisher that writes each message in its own segment.
//   - The publish trace (the bench's per-leg seam) sees each handed position once, in order, with
//     popped <= handed.
//   - The publisher thread runs with the short EEVDF slice (Linux >= 6.12; skipped before).
#include "daemon/mqtt/mqtt_publisher.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <linux/tcp.h>  // tcp_info with tcpi_segs_in (glibc's netinet/tcp.h has an older one)
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

using Clock = std::chrono::steady_clock;

// One client, on its own thread. Counts the PUBLISH packets whose topic contains "/tags/".
class FakeBroker {
 public:
  FakeBroker() {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_fd_, 4) != 0 ||
        ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
      ADD_FAILURE() << "fake broker: cannot listen on loopback";
      return;
    }
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { Serve(); });
  }
  ~FakeBroker() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (client_fd_ >= 0) ::close(client_fd_);
    if (listen_fd_ >= 0) ::close(listen_fd_);
  }
  uint16_t port() const { return port_; }
  bool connected() const { return connected_.load(); }
  size_t positions() const { return positions_.load(); }
  // TCP segments received from the client so far (0 before it connected).
  uint64_t segments_in() const {
    const int fd = client_fd_.load();
    if (fd < 0) return 0;
    tcp_info info{};
    socklen_t len = sizeof info;
    if (::getsockopt(fd, IPPROTO_TCP, TCP_INFO, &info, &len) != 0) return 0;
    return info.tcpi_segs_in;
  }

 private:
  void Serve() {
    while (!stop_ && client_fd_ < 0) {
      pollfd p{listen_fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) > 0) client_fd_ = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    }
    std::vector<uint8_t> buf;
    uint8_t chunk[65536];
    while (!stop_) {
      pollfd p{client_fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = ::read(client_fd_, chunk, sizeof chunk);
      if (n <= 0) return;
      buf.insert(buf.end(), chunk, chunk + n);
      size_t used = 0;
      while (true) {  // whole packets: type byte, remaining length (varint), body
        size_t at = used + 1;
        uint32_t len = 0;
        int shift = 0;
        bool complete = false;
        while (at < buf.size() && shift <= 21) {
          len |= uint32_t(buf[at] & 0x7f) << shift;
          shift += 7;
          if ((buf[at++] & 0x80) == 0) {
            complete = true;
            break;
          }
        }
        if (!complete || buf.size() - at < len) break;
        OnPacket(buf[used], buf.data() + at, len);
        used = at + len;
      }
      buf.erase(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(used));
    }
  }
  void OnPacket(uint8_t header, const uint8_t* body, uint32_t len) {
    const uint8_t type = header >> 4;
    if (type == 1) {  // CONNECT -> CONNACK accepted
      const uint8_t connack[] = {0x20, 0x02, 0x00, 0x00};
      [[maybe_unused]] const ssize_t w = ::write(client_fd_, connack, sizeof connack);
      connected_ = true;
    } else if (type == 3 && len >= 2) {  // PUBLISH
      const size_t topic_len = size_t(body[0]) << 8 | body[1];
      const std::string topic(reinterpret_cast<const char*>(body) + 2, std::min<size_t>(topic_len, len - 2));
      const int qos = (header >> 1) & 3;
      if (qos == 1 && len >= 4 + topic_len) {
        const uint8_t puback[] = {0x40, 0x02, body[2 + topic_len], body[3 + topic_len]};
        [[maybe_unused]] const ssize_t w = ::write(client_fd_, puback, sizeof puback);
      }
      if (topic.find("/tags/") != std::string::npos) positions_.fetch_add(1);
    } else if (type == 12) {  // PINGREQ -> PINGRESP
      const uint8_t pingresp[] = {0xd0, 0x00};
      [[maybe_unused]] const ssize_t w = ::write(client_fd_, pingresp, sizeof pingresp);
    }
  }

  int listen_fd_ = -1;
  std::atomic<int> client_fd_{-1};
  uint16_t port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<bool> connected_{false};
  std::atomic<size_t> positions_{0};
  std::thread thread_;
};

MqttOptions Options(uint16_t port) {
  MqttOptions o;
  o.url = "mqtt://127.0.0.1:" + std::to_string(port);
  o.host = "127.0.0.1";
  o.port = port;
  o.client_id = "publisher-test";
  o.site = "t";
  o.prefix = "uwb/t";
  o.version = "test";
  o.thread_nice = 0;
  return o;
}

PositionUpdate Update(uint64_t tag, int64_t t_ns) {
  PositionUpdate u;
  u.tag_device_id = 0xdeca000000000000ULL + tag;
  u.t_ns = t_ns;
  u.server.valid = true;
  u.server.position_m = Vector3(1.0 + 0.01 * double(tag), 2.0, 1.0);
  u.server.covariance_m2 = Matrix3::Identity() * 0.005;
  return u;
}

template <typename F>
bool WaitUntil(F f, std::chrono::seconds limit) {
  const auto end = Clock::now() + limit;
  while (Clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return f();
}

TEST(MqttPublisher, ABurstLeavesInFewSegmentsAndEveryPositionIsTraced) {
  FakeBroker broker;
  ASSERT_NE(broker.port(), 0);
  MetricsRegistry metrics;
  PositionHub hub(&metrics);
  MqttPublisher publisher(Options(broker.port()), &hub, &metrics);
  std::mutex mu;
  std::vector<int64_t> traced;  // t_ns in the order handed
  bool ordered = true;
  // The first position holds the MQTT thread in the trace until the rest of the burst is queued:
  // then the burst waits in the ring at once, whatever the scheduler does.
  std::atomic<bool> holding{false}, release{false};
  publisher.SetPublishTrace([&](const PositionUpdate& u, int64_t popped_ns, int64_t handed_ns) {
    {
      std::lock_guard<std::mutex> lock(mu);
      if (popped_ns <= 0 || handed_ns < popped_ns) ordered = false;
      traced.push_back(u.t_ns);
    }
    if (u.t_ns == 1000) {
      holding = true;
      while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  ASSERT_TRUE(publisher.Start().ok());
  ASSERT_TRUE(WaitUntil([&] { return publisher.state() == MqttState::kConnected && broker.connected(); },
                        std::chrono::seconds(10)));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the retained "online" status has gone out

  // A burst of kBurst updates queued while the thread is busy with the first (the case of a
  // publisher that fell behind).
  // 600 (~330 KB): fewer than kMaxOutstanding, so a listener thread that is slow to read on a busy
  // machine cannot turn any of them into broker_slow drops.
  constexpr size_t kBurst = 600;
  static_assert(kBurst < MqttPublisher::kMaxOutstanding);
  const uint64_t segs0 = broker.segments_in();
  hub.Publish(Update(0, 1000));
  ASSERT_TRUE(WaitUntil([&] { return holding.load(); }, std::chrono::seconds(10)));
  for (size_t i = 1; i < kBurst; ++i) hub.Publish(Update(i % 50, int64_t(1000 + i)));
  release = true;
  ASSERT_TRUE(WaitUntil([&] { return broker.positions() >= kBurst; }, std::chrono::seconds(20)))
      << broker.positions() << " of " << kBurst << " positions arrived; dropped " << publisher.dropped();
  const uint64_t segs = broker.segments_in() - segs0;
  std::fprintf(stderr, "%zu position messages in %llu TCP segments\n", kBurst, static_cast<unsigned long long>(segs));
  // One segment per message (or nearly: the kernel's autocorking merges some; 1113 of 2000 without
  // the cork) is the behaviour this guards against; corked batches of up to 512 fill segments of
  // up to 64 KiB (a handful in all). A generous bound: a tenth.
  EXPECT_LT(segs, kBurst / 10) << "the burst was written one segment per message";
  EXPECT_EQ(publisher.dropped(), 0u);

  {
    std::lock_guard<std::mutex> lock(mu);
    ASSERT_EQ(traced.size(), kBurst);
    EXPECT_TRUE(ordered) << "popped_ns > handed_ns or unset";
    for (size_t i = 0; i < kBurst; ++i) ASSERT_EQ(traced[i], int64_t(1000 + i)) << "at " << i;
  }

  // A lone update after the burst still arrives (nothing is left corked).
  hub.Publish(Update(7, 5000));
  EXPECT_TRUE(WaitUntil([&] { return broker.positions() >= kBurst + 1; }, std::chrono::seconds(10)));
  publisher.Stop();
}

// Whether a thread can set its own EEVDF slice here (sched_setattr's sched_runtime for SCHED_OTHER
// read back by sched_getattr), probed on a thread of the test's own.
bool KernelHasCustomSlices() {
  struct Attr {
    uint32_t size = sizeof(Attr), policy = 0;
    uint64_t flags = 0;
    int32_t nice = 0;
    uint32_t priority = 0;
    uint64_t runtime = 0, deadline = 0, period = 0;
  };
  bool yes = false;
  std::thread([&yes] {
    const auto tid = static_cast<pid_t>(::syscall(SYS_gettid));
    errno = 0;
    Attr a;
    a.nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
    a.runtime = 300'000;
    Attr back;
    yes = errno == 0 && ::syscall(SYS_sched_setattr, tid, &a, 0) == 0 &&
          ::syscall(SYS_sched_getattr, tid, &back, sizeof back, 0) == 0 && back.runtime == 300'000;
  }).join();
  return yes;
}

// The publisher thread asks for the short scheduler slice (kThreadSliceNs) and the kernel applies
// it: /proc/self/task/<tid>/sched of the thread named uwbd-mqtt shows se.slice.
TEST(MqttPublisher, ThreadRunsWithTheShortSchedulerSlice) {
  FakeBroker broker;
  MetricsRegistry metrics;
  PositionHub hub(&metrics);
  MqttOptions o = Options(broker.port());
  o.thread_nice = 5;  // the slice comes with any nice value
  MqttPublisher publisher(o, &hub, &metrics);
  ASSERT_TRUE(publisher.Start().ok());
  ASSERT_TRUE(WaitUntil([&] { return publisher.state() == MqttState::kConnected; }, std::chrono::seconds(10)));
  std::string sched;
  int thread_nice = 100;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(e.path() / "comm");
    std::string name;
    if (std::getline(comm, name) && name == "uwbd-mqtt") {
      std::ifstream in(e.path() / "sched");
      sched.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      errno = 0;
      const int n = ::getpriority(PRIO_PROCESS, static_cast<id_t>(std::stoi(e.path().filename().string())));
      if (errno == 0) thread_nice = n;
    }
  }
  ASSERT_FALSE(sched.empty()) << "no thread named uwbd-mqtt";
  // The slice request keeps the nice value the thread set (the test process's + 5, at most 19).
  errno = 0;
  const int base = ::getpriority(PRIO_PROCESS, 0);
  ASSERT_EQ(errno, 0);
  EXPECT_EQ(thread_nice, std::min(19, base + 5));
  const size_t at = sched.find("se.slice");
  if (!KernelHasCustomSlices() || at == std::string::npos) {
    publisher.Stop();
    GTEST_SKIP() << "this kernel has no custom EEVDF slices (Linux < 6.12)";
  }
  const size_t colon = sched.find(':', at);
  const uint64_t slice = std::stoull(sched.substr(colon + 1));
  EXPECT_EQ(publisher.thread_slice_ns(), MqttPublisher::kThreadSliceNs);
  EXPECT_EQ(slice, MqttPublisher::kThreadSliceNs) << sched.substr(at, 80);
  publisher.Stop();
}

}  // namespace
}  // namespace uwb
