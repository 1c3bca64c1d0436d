#include "daemon/ingest/udp_socket.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace uwb {
namespace {

int64_t RealtimeNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// kUnavailable "<what>: <strerror(errno)>".
Status Errno(const char* what) {
  return Status(StatusCode::kUnavailable, std::string(what) + ": " + std::strerror(errno));
}

// Opens and binds one socket; its fd.
Result<int> OpenSocket(int family, const void* addr, uint16_t port, bool v6only) {
  const int fd = ::socket(family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, IPPROTO_UDP);
  if (fd < 0) return Errno("socket");
  const int one = 1;
  if (family == AF_INET6 && v6only) ::setsockopt(fd, IPPROTO_IPV6, IPV6_V6ONLY, &one, sizeof one);
  ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
  ::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
  const int rcvbuf = 8 << 20;
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_storage ss{};
  socklen_t len = 0;
  if (family == AF_INET) {
    auto* a = reinterpret_cast<sockaddr_in*>(&ss);
    a->sin_family = AF_INET;
    a->sin_port = htons(port);
    std::memcpy(&a->sin_addr, addr, 4);
    len = sizeof(sockaddr_in);
  } else {
    auto* a = reinterpret_cast<sockaddr_in6*>(&ss);
    a->sin6_family = AF_INET6;
    a->sin6_port = htons(port);
    std::memcpy(&a->sin6_addr, addr, 16);
    len = sizeof(sockaddr_in6);
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&ss), len) != 0) {
    Status failed = Errno("bind");
    ::close(fd);
    return failed;
  }
  return fd;
}

uint16_t BoundPort(int fd) {
  sockaddr_storage ss{};
  socklen_t len = sizeof ss;
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&ss), &len) != 0) return 0;
  if (ss.ss_family == AF_INET) return ntohs(reinterpret_cast<sockaddr_in*>(&ss)->sin_port);
  return ntohs(reinterpret_cast<sockaddr_in6*>(&ss)->sin6_port);
}

}  // namespace

SourceKey PeerAddress::key() const {
  SourceKey k{};
  if (addr.ss_family == AF_INET) {
    k[10] = 0xff;
    k[11] = 0xff;
    std::memcpy(k.data() + 12, &reinterpret_cast<const sockaddr_in*>(&addr)->sin_addr, 4);
  } else if (addr.ss_family == AF_INET6) {
    std::memcpy(k.data(), &reinterpret_cast<const sockaddr_in6*>(&addr)->sin6_addr, 16);
  }
  return k;
}

std::string PeerAddress::ToString() const {
  char buf[INET6_ADDRSTRLEN] = {0};
  if (addr.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
    ::inet_ntop(AF_INET, &a->sin_addr, buf, sizeof buf);
    return std::string(buf) + ":" + std::to_string(ntohs(a->sin_port));
  }
  if (addr.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
    ::inet_ntop(AF_INET6, &a->sin6_addr, buf, sizeof buf);
    return "[" + std::string(buf) + "]:" + std::to_string(ntohs(a->sin6_port));
  }
  return "?";
}

bool PeerAddress::operator==(const PeerAddress& o) const {
  return len == o.len && std::memcmp(&addr, &o.addr, len) == 0;
}

UdpEndpoints::UdpEndpoints()
    : buffers_(kBatch), msgs_(kBatch), iovs_(kBatch), addrs_(kBatch), controls_(kBatch) {}

UdpEndpoints::~UdpEndpoints() { Close(); }

void UdpEndpoints::Close() {
  for (size_t i = 0; i < fd_count_; ++i) ::close(fds_[i]);
  fds_ = {-1, -1};
  fd_count_ = 0;
}

Status UdpEndpoints::Open(const std::string& bind, uint16_t port) {
  Close();
  in_addr a4{};
  in6_addr a6{};
  const bool is4 = ::inet_pton(AF_INET, bind.c_str(), &a4) == 1;
  const bool is6 = !is4 && ::inet_pton(AF_INET6, bind.c_str(), &a6) == 1;
  if (!is4 && !is6) return Status(StatusCode::kInvalidArgument, "not an IPv4 or IPv6 literal: " + bind);
  auto add = [&](int fd, int family) {
    fds_[fd_count_] = fd;
    families_[fd_count_] = family;
    kernel_drops_seen_[fd_count_] = 0;  // a new socket counts from 0
    ++fd_count_;
  };
  if (is4) {
    const Result<int> opened = OpenSocket(AF_INET, &a4, port, false);
    if (!opened.ok()) return opened.status();
    const int fd = *opened;
    add(fd, AF_INET);
    port_ = BoundPort(fd);
    // Wildcard and loopback also get their IPv6 counterpart on the same port (best effort).
    in6_addr peer6{};
    bool want6 = false;
    if (a4.s_addr == htonl(INADDR_ANY)) {
      peer6 = in6addr_any;
      want6 = true;
    } else if (a4.s_addr == htonl(INADDR_LOOPBACK)) {
      peer6 = in6addr_loopback;
      want6 = true;
    }
    if (want6) {
      // Best effort: without an IPv6 stack the IPv4 socket alone serves, so a failure is dropped.
      if (const Result<int> fd6 = OpenSocket(AF_INET6, &peer6, port_, true); fd6.ok()) add(*fd6, AF_INET6);
    }
  } else {
    const bool any = std::memcmp(&a6, &in6addr_any, sizeof a6) == 0;
    const Result<int> opened = OpenSocket(AF_INET6, &a6, port, true);
    if (!opened.ok()) return opened.status();
    const int fd = *opened;
    add(fd, AF_INET6);
    port_ = BoundPort(fd);
    if (any) {
      in_addr any4{};
      any4.s_addr = htonl(INADDR_ANY);
      const Result<int> fd4 = OpenSocket(AF_INET, &any4, port_, false);
      if (!fd4.ok()) {
        Close();
        return fd4.status();
      }
      add(*fd4, AF_INET);
    }
  }
  return Status::Ok();
}

size_t UdpEndpoints::Receive(size_t index, std::span<ReceivedDatagram> out) {
  if (index >= fd_count_) return 0;
  const size_t n = std::min(out.size(), kBatch);
  for (size_t i = 0; i < n; ++i) {
    iovs_[i].iov_base = buffers_[i].data();
    iovs_[i].iov_len = kMaxDatagram;
    msghdr& h = msgs_[i].msg_hdr;
    h = msghdr{};
    h.msg_name = &addrs_[i];
    h.msg_namelen = sizeof(sockaddr_storage);
    h.msg_iov = &iovs_[i];
    h.msg_iovlen = 1;
    h.msg_control = controls_[i].data();
    h.msg_controllen = controls_[i].size();
    msgs_[i].msg_len = 0;
  }
  const int got = ::recvmmsg(fds_[index], msgs_.data(), static_cast<unsigned>(n), MSG_DONTWAIT, nullptr);
  if (got <= 0) {
    if (got < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) ++receive_errors_;
    return 0;
  }
  const int64_t fallback = RealtimeNs();
  for (int i = 0; i < got; ++i) {
    ReceivedDatagram& d = out[size_t(i)];
    msghdr& h = msgs_[size_t(i)].msg_hdr;
    d.truncated = (h.msg_flags & MSG_TRUNC) != 0;
    d.bytes = std::span<const uint8_t>(buffers_[size_t(i)].data(),
                                       std::min<size_t>(msgs_[size_t(i)].msg_len, kMaxDatagram));
    d.from.len = h.msg_namelen;
    std::memcpy(&d.from.addr, &addrs_[size_t(i)], std::min<size_t>(h.msg_namelen, sizeof(sockaddr_storage)));
    d.rx_realtime_ns = fallback;
    for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        d.rx_realtime_ns = int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
        uint32_t total = 0;  // cumulative for the socket, wraps at 2^32
        std::memcpy(&total, CMSG_DATA(c), sizeof total);
        const uint32_t fresh = total - kernel_drops_seen_[index];
        if (fresh != 0 && fresh < 0x80000000u) {  // never backwards
          kernel_drops_seen_[index] = total;
          kernel_drops_.fetch_add(fresh, std::memory_order_relaxed);
          if (kernel_drop_counter_ != nullptr) kernel_drop_counter_->Increment(fresh);
        }
      }
    }
    d.socket_index = static_cast<int>(index);
  }
  return static_cast<size_t>(got);
}

bool UdpEndpoints::Send(std::span<const uint8_t> bytes, const PeerAddress& to) {
  for (size_t i = 0; i < fd_count_; ++i) {
    if (families_[i] != to.addr.ss_family) continue;
    const ssize_t n = ::sendto(fds_[i], bytes.data(), bytes.size(), MSG_DONTWAIT,
                               reinterpret_cast<const sockaddr*>(&to.addr), to.len);
    if (n == static_cast<ssize_t>(bytes.size())) return true;
    ++send_errors_;
    return false;
  }
  ++send_errors_;
  return false;
}

}  // namespace uwb
