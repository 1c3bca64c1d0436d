#include "daemon/ingest/udp_socket.h"

#include <arpa/inet.h>
#include <poll.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <thread>

namespace uwb {
namespace {

TEST(UdpEndpoints, BatchedReceiveOnLoopbackWithSourceAndTimestamp) {
  UdpEndpoints u;
  const Status opened = u.Open("127.0.0.1", 0);
  ASSERT_TRUE(opened.ok()) << opened.ToString();
  ASSERT_NE(u.port(), 0);
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(u.port());
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::array<uint8_t, 3000> big{};
  for (int i = 0; i < 100; ++i) {
    big[0] = uint8_t(i);
    const size_t len = i == 99 ? big.size() : size_t(10 + i);
    ASSERT_EQ(::sendto(s, big.data(), len, 0, reinterpret_cast<sockaddr*>(&to), sizeof to), ssize_t(len));
  }
  std::array<ReceivedDatagram, UdpEndpoints::kBatch> batch{};
  size_t total = 0, calls = 0;
  bool saw_truncated = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  PeerAddress from;
  while (total < 100 && std::chrono::steady_clock::now() < deadline) {
    const size_t n = u.Receive(0, batch);
    if (n == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    ++calls;
    for (size_t i = 0; i < n; ++i) {
      EXPECT_EQ(batch[i].bytes[0], uint8_t(total + i));
      EXPECT_GT(batch[i].rx_realtime_ns, 1'600'000'000'000'000'000);
      if (batch[i].truncated) saw_truncated = true;
      else EXPECT_EQ(batch[i].bytes.size(), 10 + total + i);
      from = batch[i].from;
    }
    total += n;
  }
  EXPECT_EQ(total, 100u);
  EXPECT_LT(calls, 100u);  // batched
  EXPECT_TRUE(saw_truncated);
  EXPECT_EQ(from.ToString().rfind("127.0.0.1:", 0), 0u);
  // Reply to the source.
  const std::array<uint8_t, 4> reply{1, 2, 3, 4};
  ASSERT_TRUE(u.Send(reply, from));
  std::array<uint8_t, 16> got{};
  timeval tv{1, 0};
  ::setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  EXPECT_EQ(::recv(s, got.data(), got.size(), 0), 4);
  ::close(s);
}

// A flood into a tiny receive buffer: the kernel drops datagrams uwbd never sees; SO_RXQ_OVFL
// reports how many with the next datagram read, so every datagram sent is either read or counted.
TEST(UdpEndpoints, CountsDatagramsTheKernelDroppedOnAFullReceiveBuffer) {
  UdpEndpoints u;
  Counter metric;
  u.set_kernel_drop_counter(&metric);
  const Status opened = u.Open("127.0.0.1", 0);
  ASSERT_TRUE(opened.ok()) << opened.ToString();
  const int small = 4096;  // the kernel doubles it and keeps a minimum; either way a few datagrams
  ASSERT_EQ(::setsockopt(u.fds()[0], SOL_SOCKET, SO_RCVBUF, &small, sizeof small), 0);
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(u.port());
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::array<uint8_t, 1000> payload{};
  std::array<ReceivedDatagram, UdpEndpoints::kBatch> batch{};
  size_t received = 0;
  auto drain = [&] {
    for (size_t n; (n = u.Receive(0, batch)) > 0;) received += n;
  };
  auto wait_readable = [&] {
    pollfd p{u.fds()[0], POLLIN, 0};
    return ::poll(&p, 1, 5000) == 1;
  };
  constexpr size_t kFlood = 300;
  for (size_t i = 0; i < kFlood; ++i) {
    ASSERT_EQ(::sendto(s, payload.data(), payload.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to),
              ssize_t(payload.size()));
  }
  ASSERT_TRUE(wait_readable());
  drain();
  ASSERT_GT(received, 0u);
  ASSERT_LT(received, kFlood) << "the flood did not overflow the receive buffer";
  // The drops are reported with the next datagram queued after them.
  ASSERT_EQ(::sendto(s, payload.data(), payload.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to),
            ssize_t(payload.size()));
  ASSERT_TRUE(wait_readable());
  drain();
  EXPECT_GT(u.kernel_drops(), 0u);
  EXPECT_EQ(received + u.kernel_drops(), kFlood + 1);
  EXPECT_EQ(metric.value(), u.kernel_drops());
  // Counted once: more traffic without drops adds nothing.
  ASSERT_EQ(::sendto(s, payload.data(), 10, 0, reinterpret_cast<sockaddr*>(&to), sizeof to), 10);
  ASSERT_TRUE(wait_readable());
  const uint64_t drops = u.kernel_drops();
  drain();
  EXPECT_EQ(u.kernel_drops(), drops);
  EXPECT_EQ(received + u.kernel_drops(), kFlood + 2);
  ::close(s);
}

TEST(UdpEndpoints, RejectsBadBindAddress) {
  UdpEndpoints u;
  const Status st = u.Open("not-an-ip", 0);
  EXPECT_FALSE(st.ok());
  EXPECT_STRNE(st.message(), "");
}

}  // namespace
}  // namespace uwb
