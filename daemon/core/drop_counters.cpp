#include "daemon/core/drop_counters.h"

#include "daemon/metrics/metrics_registry.h"

namespace uwb {

const char* DropReasonName(DropReason r) {
  switch (r) {
    case DropReason::kTooLarge: return "too_large";
    case DropReason::kTruncated: return "truncated";
    case DropReason::kBadMagic: return "bad_magic";
    case DropReason::kBadVersion: return "bad_version";
    case DropReason::kBadFlags: return "bad_flags";
    case DropReason::kWrongDirection: return "wrong_direction";
    case DropReason::kWrongDevice: return "wrong_device";
    case DropReason::kUnsealedNotHello: return "unsealed_not_hello";
    case DropReason::kNoSession: return "no_session";
    case DropReason::kReplayed: return "replayed";
    case DropReason::kAuthFailed: return "auth_failed";
    case DropReason::kUnknownDevice: return "unknown_device";
    case DropReason::kRejectedDevice: return "rejected_device";
    case DropReason::kDecodeError: return "decode_error";
    case DropReason::kBadHello: return "bad_hello";
    case DropReason::kKeyMismatch: return "key_mismatch";
    case DropReason::kRateLimited: return "rate_limited";
    case DropReason::kHelloRateLimited: return "hello_rate_limited";
    case DropReason::kPendingLimit: return "pending_limit";
    case DropReason::kStoreError: return "store_error";
    case DropReason::kBadProof: return "bad_proof";
    case DropReason::kNotApproved: return "not_approved";
    case DropReason::kCount: break;
  }
  return "unknown";
}

DropReason DropReasonOf(RejectReason r) {
  switch (r) {
    case RejectReason::kTooLarge: return DropReason::kTooLarge;
    case RejectReason::kTruncated: return DropReason::kTruncated;
    case RejectReason::kBadMagic: return DropReason::kBadMagic;
    case RejectReason::kBadVersion: return DropReason::kBadVersion;
    case RejectReason::kBadFlags: return DropReason::kBadFlags;
    case RejectReason::kWrongDirection: return DropReason::kWrongDirection;
    case RejectReason::kWrongDevice: return DropReason::kWrongDevice;
    case RejectReason::kUnsealedNotHello: return DropReason::kUnsealedNotHello;
    case RejectReason::kNoSession: return DropReason::kNoSession;
    case RejectReason::kReplayed: return DropReason::kReplayed;
    case RejectReason::kAuthFailed: return DropReason::kAuthFailed;
    case RejectReason::kCount: break;
  }
  return DropReason::kDecodeError;
}

DropCounters::DropCounters(MetricsRegistry& metrics) {
  auto& family = metrics.AddCounterFamily("uwbd_datagrams_dropped_total", "Datagrams dropped, by reason.", {"reason"});
  for (size_t i = 0; i < counters_.size(); ++i) {
    counters_[i] = &family.WithLabels({DropReasonName(static_cast<DropReason>(i))});
  }
}

void DropCounters::Count(DropReason r) { counters_[size_t(r)]->Increment(); }

uint64_t DropCounters::value(DropReason r) const { return counters_[size_t(r)]->value(); }

}  // namespace uwb
