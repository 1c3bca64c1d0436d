// DatagramTransport: how the gateway core sends a device-protocol datagram. The asio wiring sends on
// its UDP sockets (daemon/ingest/udp_socket.h); the test harness keeps what was sent in memory.
// Receiving is the other direction: whoever owns the sockets hands each datagram to
// GatewayCore::OnDatagram.
// Thread-safety: called on the core's thread only.
#pragma once

#include <cstdint>
#include <span>

#include "daemon/ingest/udp_socket.h"

namespace uwb {

class DatagramTransport {
 public:
  virtual ~DatagramTransport() = default;
  // Queues `bytes` for `to`; false if it could not be queued (nothing is retried here).
  virtual bool Send(std::span<const uint8_t> bytes, const PeerAddress& to) = 0;
};

}  // namespace uwb
