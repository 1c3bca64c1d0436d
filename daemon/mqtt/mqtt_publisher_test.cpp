// MqttPublisher's socket behaviour against a minimal MQTT 3.1.1 listener in the test (no mosquitto):
// it accepts one client, answers CONNECT with CONNACK and PUBLISH QoS 1 with PUBACK, parses every
// packet, and reads the kernel's count of TCP segments it received (TCP_INFO tcpi_segs_in).
//   - A burst of position updates queued at once leaves in far fewer TCP segments than messages
//     (one corked batch per wake-up, not one segment per message: the datagram -> on_message latency
//     under load, docs/mqtt.md). Fails on a publisher that writes each message in its own segment.
//   - The publish trace (the bench's per-leg seam) sees each handed position once, in order, with
//     popped <= handed.
#include "daemon/mqtt/mqtt_publisher.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <linux/tcp.h>  // tcp_info with tcpi_segs_in (glibc's netinet/tcp.h has an older one)
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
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
  publisher.SetPublishTrace([&](const PositionUpdate& u, int64_t popped_ns, int64_t handed_ns) {
    std::lock_guard<std::mutex> lock(mu);
    if (popped_ns <= 0 || handed_ns < popped_ns) ordered = false;
    traced.push_back(u.t_ns);
  });
  ASSERT_TRUE(publisher.Start().ok());
  ASSERT_TRUE(WaitUntil([&] { return publisher.state() == MqttState::kConnected && broker.connected(); },
                        std::chrono::seconds(10)));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the retained "online" status has gone out

  // A burst far faster than one message per wake-up: the hub's Publish() copies a struct, the
  // publisher formats JSON and writes for each message, so several are queued at each wake-up.
  constexpr size_t kBurst = 2000;
  const uint64_t segs0 = broker.segments_in();
  for (size_t i = 0; i < kBurst; ++i) hub.Publish(Update(i % 50, int64_t(1000 + i)));
  ASSERT_TRUE(WaitUntil([&] { return broker.positions() >= kBurst; }, std::chrono::seconds(20)))
      << broker.positions() << " of " << kBurst << " positions arrived; dropped " << publisher.dropped();
  const uint64_t segs = broker.segments_in() - segs0;
  std::fprintf(stderr, "%zu position messages in %llu TCP segments\n", kBurst, static_cast<unsigned long long>(segs));
  // One segment per message (or nearly) is the behaviour this guards against; batches make it a
  // small fraction. A generous bound: a quarter.
  EXPECT_LT(segs, kBurst / 4) << "the burst was written one segment per message";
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

}  // namespace
}  // namespace uwb
