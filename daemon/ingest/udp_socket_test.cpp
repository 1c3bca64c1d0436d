#include "daemon/ingest/udp_socket.h"

#include <arpa/inet.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <thread>

namespace uwb {
namespace {

TEST(UdpEndpoints, BatchedReceiveOnLoopbackWithSourceAndTimestamp) {
  UdpEndpoints u;
  std::string error;
  ASSERT_TRUE(u.Open("127.0.0.1", 0, &error)) << error;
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

TEST(UdpEndpoints, RejectsBadBindAddress) {
  UdpEndpoints u;
  std::string error;
  EXPECT_FALSE(u.Open("not-an-ip", 0, &error));
  EXPECT_FALSE(error.empty());
}

}  // namespace
}  // namespace uwb
