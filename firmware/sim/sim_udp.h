// SimUdp: hal::Udp whose far end is a hook.
//
// The uwbsim main connects the send hook to a real socket (real-time mode) or to an in-process sink
// (offline mode), and pushes datagrams from the gateway in with Deliver(). Bounded inbound queue
// (datagrams beyond inbound_capacity are dropped, as a socket buffer would). Not thread-safe: call
// Deliver() from the simulation thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <span>
#include <vector>

#include "firmware/hal/udp.h"

namespace uwb::sim {

class SimUdp final : public hal::Udp {
 public:
  using SendHook = std::function<void(const hal::UdpEndpoint& to, std::span<const uint8_t> datagram)>;

  explicit SimUdp(size_t inbound_capacity = 64) : capacity_(inbound_capacity) {}

  Status SetGateway(const hal::UdpEndpoint& gateway) override;
  Status Send(const uint8_t* data, size_t len) override;
  Result<size_t> Receive(uint8_t* out, size_t capacity) override;

  void SetSendHook(SendHook hook) { hook_ = std::move(hook); }
  void SetLinkUp(bool up) { link_up_ = up; }
  // A datagram from the gateway to this board. False if the queue was full (dropped).
  bool Deliver(std::span<const uint8_t> datagram);
  const hal::UdpEndpoint* gateway() const { return has_gateway_ ? &gateway_ : nullptr; }
  uint64_t sent() const { return sent_; }

 private:
  size_t capacity_;
  SendHook hook_;
  bool link_up_ = true;
  bool has_gateway_ = false;
  hal::UdpEndpoint gateway_;
  std::deque<std::vector<uint8_t>> inbound_;
  uint64_t sent_ = 0;
};

}  // namespace uwb::sim
