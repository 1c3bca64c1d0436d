// DropReason and DropCounters: why the gateway dropped a datagram, counted in
// uwbd_datagrams_dropped_total{reason}. The first reasons are the FrameOpener's (RejectReason,
// core/protocol/frame_codec.h), mapped one by one in DropReasonOf; the rest are the gateway's own.
// Thread-safety: Count on the core thread; value() from any thread (the counters are atomic).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/protocol/frame_codec.h"

namespace uwb {

class Counter;
class MetricsRegistry;

enum class DropReason : uint8_t {
  // FrameOpener rejections (DropReasonOf)
  kTooLarge, kTruncated, kBadMagic, kBadVersion, kBadFlags, kWrongDirection, kWrongDevice,
  kUnsealedNotHello, kNoSession, kReplayed, kAuthFailed,
  kUnknownDevice,     // sealed frame of a device the gateway does not know
  kRejectedDevice,    // anything from a rejected device (Hello included)
  kDecodeError,       // payload is not an Uplink
  kBadHello,          // Hello whose device id or key is malformed
  kKeyMismatch,       // Hello of a known approved/rejected device with a different key
  kRateLimited,
  kHelloRateLimited,
  kPendingLimit,
  kStoreError,
  kBadProof,          // a sealed proof that opened but carries no matching Hello
  kNotApproved,       // data (not Hello) in the session of a pending device
  kCount,
};

// Label value, e.g. "auth_failed". Never null.
const char* DropReasonName(DropReason r);
// The drop reason of a FrameOpener rejection (an explicit mapping, not an order).
DropReason DropReasonOf(RejectReason r);

class DropCounters {
 public:
  explicit DropCounters(MetricsRegistry& metrics);
  void Count(DropReason r);
  uint64_t value(DropReason r) const;

 private:
  std::array<Counter*, size_t(DropReason::kCount)> counters_{};
};

}  // namespace uwb
