#include "daemon/core/frame_intake.h"

#include "daemon/metrics/metrics_registry.h"

namespace uwb {

FrameIntake::FrameIntake(RateLimitOptions rate_limit, DeviceRegistry& registry, DropCounters& drops,
                         SourceRateLimiter& hello_limiter, MetricsRegistry& m)
    : rate_limiter_(rate_limit), registry_(registry), drops_(drops), hello_limiter_(hello_limiter) {
  packets_ = &m.AddCounter("uwbd_datagrams_received_total", "Device-protocol datagrams received.");
  bytes_ = &m.AddCounter("uwbd_datagram_bytes_received_total", "Bytes of device-protocol datagrams received.");
}

IntakeVerdict FrameIntake::Take(const ReceivedDatagram& d, int64_t now_ns) {
  packets_->Increment();
  bytes_->Increment(d.bytes.size());
  if (!rate_limiter_.Allow(d.from.key(), now_ns)) return Drop(DropReason::kRateLimited);
  if (d.truncated) return Drop(DropReason::kTooLarge);
  IntakeVerdict v;
  switch (ParseFrameHeader(d.bytes, &v.header)) {
    case HeaderError::kNone: break;
    case HeaderError::kTruncated: return Drop(DropReason::kTruncated);
    case HeaderError::kBadMagic: return Drop(DropReason::kBadMagic);
    case HeaderError::kBadVersion: return Drop(DropReason::kBadVersion);
  }
  if (!v.header.sealed()) {
    const OpenedFrame f = hello_opener_.Open(d.bytes, payload_);
    if (!f.ok()) return Drop(DropReasonOf(f.reason));
    if (!uplink_.ParseFromArray(payload_.data(), static_cast<int>(f.payload_size))) {
      return Drop(DropReason::kDecodeError);
    }
    if (uplink_.items_size() == 0) return Drop(DropReason::kBadHello);
    for (const v1::UplinkMessage& m : uplink_.items()) {
      if (m.item_case() != v1::UplinkMessage::kHello) return Drop(DropReason::kUnsealedNotHello);
    }
    if (!hello_limiter_.Allow(d.from.key(), now_ns)) return Drop(DropReason::kHelloRateLimited);
    v.kind = IntakeVerdict::Kind::kHello;
    return v;
  }
  GatewayDevice* dev = registry_.Find(v.header.device_id);
  if (dev == nullptr || !dev->session) {
    // Classify as the session-less intake does (flags, direction, size); the handshakes come next.
    const OpenedFrame f = hello_opener_.Open(d.bytes, payload_);
    if (f.reason != RejectReason::kNoSession) return Drop(DropReasonOf(f.reason));
    v.kind = IntakeVerdict::Kind::kUnsessioned;
    v.device = dev;
    v.why = RejectReason::kNoSession;
    return v;
  }
  const OpenedFrame f = dev->opener.Open(d.bytes, payload_);
  if (!f.ok()) {
    // A rebooted board proves a new session while the old one is still installed.
    if (f.reason == RejectReason::kAuthFailed || f.reason == RejectReason::kReplayed) {
      v.kind = IntakeVerdict::Kind::kUnsessioned;
      v.device = dev;
      v.why = f.reason;
      return v;
    }
    return Drop(DropReasonOf(f.reason));
  }
  if (!uplink_.ParseFromArray(payload_.data(), static_cast<int>(f.payload_size))) {
    return Drop(DropReason::kDecodeError);
  }
  v.kind = IntakeVerdict::Kind::kUplink;
  v.device = dev;
  return v;
}

}  // namespace uwb
