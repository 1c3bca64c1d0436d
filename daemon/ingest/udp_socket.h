// UdpEndpoints: the gateway's device-protocol sockets (one IPv4 and/or one IPv6 UDP socket on the
// configured address and port) with batched receive (recvmmsg) into preallocated buffers.
//
// Bind rules: bind = 0.0.0.0 -> IPv4 any; :: -> IPv6 any with IPV6_V6ONLY plus an IPv4 any socket on
// the same port; an IPv4 literal -> that address only (IPv4); an IPv6 literal -> IPv6 only;
// 127.0.0.1 (the default) -> IPv4 loopback plus IPv6 loopback ::1 on the same port when the host
// has it. Port 0 picks a free port (the IPv6 socket then reuses the port the IPv4 one got).
// Sockets are non-blocking with SO_RCVBUF raised (best effort) and SO_TIMESTAMPNS on, so each
// datagram carries its kernel receive time (CLOCK_REALTIME). SO_RXQ_OVFL is on too: the kernel
// attaches its cumulative count of datagrams it dropped on the socket (receive buffer full) to each
// datagram queued after a drop, so kernel drops are counted (kernel_drops()) as soon as the next
// datagram is read.
//
// Memory: Receive() fills a batch of up to kBatch datagrams of up to kMaxDatagram bytes, all
// preallocated at construction; no heap afterwards. Thread-safety: none; one ingest thread receives,
// and Send() may be called from the same thread only.
#pragma once

#include <netinet/in.h>
#include <sys/socket.h>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "daemon/ingest/rate_limiter.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {

// A peer address (IPv4 or IPv6 + port) as a sockaddr, comparable.
struct PeerAddress {
  sockaddr_storage addr{};
  socklen_t len = 0;
  bool valid() const { return len != 0; }
  // IPv4 as ::ffff:a.b.c.d; the port is not part of it.
  SourceKey key() const;
  std::string ToString() const;  // "1.2.3.4:5" or "[::1]:5"
  bool operator==(const PeerAddress& o) const;
};

struct ReceivedDatagram {
  std::span<const uint8_t> bytes;
  PeerAddress from;
  int64_t rx_realtime_ns = 0;  // kernel receive time (or read time if unavailable)
  bool truncated = false;      // longer than the buffer (MSG_TRUNC)
  int socket_index = 0;
};

class UdpEndpoints {
 public:
  static constexpr size_t kBatch = 64;
  static constexpr size_t kMaxDatagram = 2048;  // larger than the protocol's 1232, to detect oversize

  UdpEndpoints();
  ~UdpEndpoints();
  UdpEndpoints(const UdpEndpoints&) = delete;
  UdpEndpoints& operator=(const UdpEndpoints&) = delete;

  // Opens the sockets per the bind rules. Errors (nothing stays open): kInvalidArgument (bind is
  // not an address literal), kUnavailable (socket/bind failed, with errno text).
  Status Open(const std::string& bind, uint16_t port);
  void Close();
  uint16_t port() const { return port_; }
  // File descriptors to poll (1 or 2).
  std::span<const int> fds() const { return {fds_.data(), fd_count_}; }

  // Drains up to kBatch datagrams from socket `index` without blocking; returns how many were
  // received (0 when none is queued). The returned spans are valid until the next Receive().
  size_t Receive(size_t index, std::span<ReceivedDatagram> out);

  // Sends `bytes` to `to` on the socket of its family. False if it could not be queued.
  bool Send(std::span<const uint8_t> bytes, const PeerAddress& to);

  uint64_t receive_errors() const { return receive_errors_; }
  uint64_t send_errors() const { return send_errors_; }
  // Datagrams the kernel dropped before uwbd could read them (SO_RXQ_OVFL), over every socket since
  // construction, as far as reported by the datagrams read so far. Thread-safe (relaxed atomic).
  uint64_t kernel_drops() const { return kernel_drops_.load(std::memory_order_relaxed); }
  // Also adds every newly reported kernel drop to `counter` (e.g. uwbd_udp_kernel_drops_total);
  // it must outlive this object. Set before the first Receive().
  void set_kernel_drop_counter(Counter* counter) { kernel_drop_counter_ = counter; }

 private:
  std::array<int, 2> fds_{-1, -1};
  std::array<int, 2> families_{0, 0};
  size_t fd_count_ = 0;
  uint16_t port_ = 0;
  std::vector<std::array<uint8_t, kMaxDatagram>> buffers_;
  std::vector<mmsghdr> msgs_;
  std::vector<iovec> iovs_;
  std::vector<sockaddr_storage> addrs_;
  // SCM_TIMESTAMPNS (CMSG_SPACE(16) = 32) + SO_RXQ_OVFL (CMSG_SPACE(4) = 24), with room to spare.
  static constexpr size_t kControlBytes = 128;
  std::vector<std::array<uint8_t, kControlBytes>> controls_;
  std::array<uint32_t, 2> kernel_drops_seen_{0, 0};  // last SO_RXQ_OVFL value per socket
  std::atomic<uint64_t> kernel_drops_{0};
  Counter* kernel_drop_counter_ = nullptr;
  uint64_t receive_errors_ = 0;
  uint64_t send_errors_ = 0;
};

}  // namespace uwb
