// FrameIntake: the first stage of every device-protocol datagram — per-source rate limiting, frame
// header, the FrameOpener (session, replay window, AEAD; core/protocol/frame_codec.h) and the
// protobuf Uplink, into one reused message (no per-packet heap once warm). It decides what the
// datagram is and counts every drop by reason (DropCounters); it changes no device state except the
// opened session's replay window.
//
// Calls: DeviceRegistry::Find (the device's session opener). Called by GatewayCore::OnDatagram,
// which routes the verdict: a Hello to DeviceRegistry::OnHello, an unsessioned frame to
// DeviceRegistry::OnUnsessioned, an uplink to DeviceRegistry::Accept and the item handlers.
// Time: explicit mono_ns. Thread-safety: none; the core thread only.
#pragma once

#include <array>
#include <cstdint>

#include "core/protocol/frame_codec.h"
#include "core/protocol/frame_header.h"
#include "daemon/core/device_registry.h"
#include "daemon/core/drop_counters.h"
#include "daemon/ingest/rate_limiter.h"
#include "daemon/ingest/udp_socket.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

class Counter;
class MetricsRegistry;

struct IntakeVerdict {
  enum class Kind : uint8_t {
    kDropped,      // counted already
    kHello,        // unsealed, only Hellos, within the Hello rate: uplink().items(0).hello()
    kUnsessioned,  // sealed, no session opens it (why): maybe a handshake proof
    kUplink,       // opened and parsed under device's session: uplink()
  };
  Kind kind = Kind::kDropped;
  FrameHeader header;
  GatewayDevice* device = nullptr;  // kUplink: never null; kUnsessioned: null for unknown devices
  RejectReason why = RejectReason::kNoSession;
};

class FrameIntake {
 public:
  FrameIntake(RateLimitOptions rate_limit, DeviceRegistry& registry, DropCounters& drops,
              SourceRateLimiter& hello_limiter, MetricsRegistry& metrics);

  IntakeVerdict Take(const ReceivedDatagram& d, int64_t now_ns);
  // The Uplink of the last kHello or kUplink verdict (valid until the next Take).
  const v1::Uplink& uplink() const { return uplink_; }

 private:
  IntakeVerdict Drop(DropReason r) {
    drops_.Count(r);
    return {};
  }

  SourceRateLimiter rate_limiter_;
  DeviceRegistry& registry_;
  DropCounters& drops_;
  SourceRateLimiter& hello_limiter_;
  FrameOpener hello_opener_{Direction::kUplink};  // for unsealed frames
  std::array<uint8_t, kMaxDatagramBytes> payload_{};
  v1::Uplink uplink_;
  Counter* packets_ = nullptr;
  Counter* bytes_ = nullptr;
};

}  // namespace uwb
