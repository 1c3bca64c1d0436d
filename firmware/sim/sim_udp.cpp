#include "firmware/sim/sim_udp.h"

#include <cstring>
#include <utility>

namespace uwb::sim {

Status SimUdp::SetGateway(const hal::UdpEndpoint& gateway) {
  if (gateway.port == 0) return Status(StatusCode::kInvalidArgument, "gateway port 0");
  gateway_ = gateway;
  has_gateway_ = true;
  return Status::Ok();
}

Status SimUdp::Send(const uint8_t* data, size_t len) {
  if (len > hal::kMaxDatagramBytes) return Status(StatusCode::kInvalidArgument, "datagram too long");
  if (!has_gateway_) return Status(StatusCode::kFailedPrecondition, "no gateway configured");
  if (!link_up_) return Status(StatusCode::kUnavailable, "link down");
  ++sent_;
  if (hook_) hook_(gateway_, std::span<const uint8_t>(data, len));
  return Status::Ok();
}

Result<size_t> SimUdp::Receive(uint8_t* out, size_t capacity) {
  if (inbound_.empty()) return size_t{0};
  std::vector<uint8_t> d = std::move(inbound_.front());
  inbound_.pop_front();
  if (d.size() > capacity) return Status(StatusCode::kResourceExhausted, "datagram larger than buffer");
  if (!d.empty()) std::memcpy(out, d.data(), d.size());
  return d.size();
}

bool SimUdp::Deliver(std::span<const uint8_t> datagram) {
  if (inbound_.size() >= capacity_) return false;
  inbound_.emplace_back(datagram.begin(), datagram.end());
  return true;
}

}  // namespace uwb::sim
