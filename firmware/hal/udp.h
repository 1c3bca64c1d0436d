// hal::Udp: datagrams between a board and its gateway.
//
// The platform owns the socket; the firmware only sends to the configured gateway and polls for
// datagrams from it. Threading: one execution context. No allocation; never blocks.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"

namespace uwb::hal {

// IPv4 address (network order bytes) and port (host order).
struct UdpEndpoint {
  uint8_t ipv4[4] = {0, 0, 0, 0};
  uint16_t port = 0;

  friend bool operator==(const UdpEndpoint&, const UdpEndpoint&) = default;
};

// Largest datagram the firmware sends or accepts.
inline constexpr size_t kMaxDatagramBytes = 1024;

class Udp {
 public:
  virtual ~Udp() = default;

  // Where Send() goes. kInvalidArgument for port 0.
  virtual Status SetGateway(const UdpEndpoint& gateway) = 0;
  // Queues one datagram to the gateway (copied). kInvalidArgument if len > kMaxDatagramBytes,
  // kFailedPrecondition without a gateway, kUnavailable if the link is down or the queue is full
  // (the datagram is dropped; UDP gives no delivery guarantee anyway).
  virtual Status Send(const uint8_t* data, size_t len) = 0;
  // Non-blocking: copies the oldest pending datagram from the gateway into `out` and returns its
  // length; 0 when none is pending. A datagram longer than `capacity` is dropped and
  // kResourceExhausted returned.
  virtual Result<size_t> Receive(uint8_t* out, size_t capacity) = 0;
};

}  // namespace uwb::hal
