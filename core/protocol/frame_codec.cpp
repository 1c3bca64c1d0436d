#include "core/protocol/frame_codec.h"

#include <cstring>

namespace uwb {

const char* RejectReasonName(RejectReason reason) {
  switch (reason) {
    case RejectReason::kTooLarge: return "too_large";
    case RejectReason::kTruncated: return "truncated";
    case RejectReason::kBadMagic: return "bad_magic";
    case RejectReason::kBadVersion: return "bad_version";
    case RejectReason::kBadFlags: return "bad_flags";
    case RejectReason::kWrongDirection: return "wrong_direction";
    case RejectReason::kWrongDevice: return "wrong_device";
    case RejectReason::kUnsealedNotHello: return "unsealed_not_hello";
    case RejectReason::kNoSession: return "no_session";
    case RejectReason::kReplayed: return "replayed";
    case RejectReason::kAuthFailed: return "auth_failed";
    case RejectReason::kCount: break;
  }
  return "unknown";
}

uint64_t OpenerCounters::rejected_total() const {
  uint64_t sum = 0;
  for (uint64_t n : rejected) sum += n;
  return sum;
}

FrameOpener::FrameOpener(Direction direction, size_t max_datagram_bytes)
    : direction_(direction), max_datagram_bytes_(max_datagram_bytes) {}

void FrameOpener::SetSession(uint64_t device_id, const SessionKey& rx_key, bool keep_replay_state) {
  has_session_ = true;
  device_id_ = device_id;
  rx_key_ = rx_key;
  if (!keep_replay_state) window_.Reset();
}

void FrameOpener::ClearSession() {
  has_session_ = false;
  device_id_ = 0;
  WipeKey(&rx_key_);
  window_.Reset();
}

OpenedFrame FrameOpener::Reject(RejectReason reason, const FrameHeader& header) {
  ++counters_.rejected[static_cast<size_t>(reason)];
  OpenedFrame f;
  f.kind = OpenedFrame::Kind::kRejected;
  f.reason = reason;
  f.header = header;
  return f;
}

OpenedFrame FrameOpener::Open(std::span<const uint8_t> datagram, std::span<uint8_t> payload_out) {
  ++counters_.received;
  FrameHeader header;
  if (datagram.size() > max_datagram_bytes_) return Reject(RejectReason::kTooLarge, header);

  switch (ParseFrameHeader(datagram, &header)) {
    case HeaderError::kNone: break;
    case HeaderError::kTruncated: return Reject(RejectReason::kTruncated, header);
    case HeaderError::kBadMagic: return Reject(RejectReason::kBadMagic, header);
    case HeaderError::kBadVersion: return Reject(RejectReason::kBadVersion, header);
  }
  if ((header.flags & ~kFlagsKnownV1) != 0 || (header.sealed() && header.hello())) {
    return Reject(RejectReason::kBadFlags, header);
  }
  if (header.direction() != direction_) return Reject(RejectReason::kWrongDirection, header);
  if (has_session_ && header.device_id != device_id_) {
    return Reject(RejectReason::kWrongDevice, header);
  }

  if (!header.sealed()) {
    if (!header.hello()) return Reject(RejectReason::kUnsealedNotHello, header);
    const size_t n = datagram.size() - kFrameHeaderBytes;
    if (payload_out.size() < n) return Reject(RejectReason::kTooLarge, header);
    if (n > 0) std::memmove(payload_out.data(), datagram.data() + kFrameHeaderBytes, n);
    ++counters_.accepted_hello;
    OpenedFrame f;
    f.kind = direction_ == Direction::kUplink ? OpenedFrame::Kind::kHello : OpenedFrame::Kind::kChallenge;
    f.header = header;
    f.payload_size = n;
    return f;
  }

  if (datagram.size() < kSealOverheadBytes) return Reject(RejectReason::kTruncated, header);
  if (!has_session_) return Reject(RejectReason::kNoSession, header);
  if (payload_out.size() < datagram.size() - kSealOverheadBytes) {
    return Reject(RejectReason::kTooLarge, header);
  }
  if (window_.Check(header.counter) != ReplayWindow::Verdict::kNew) {
    return Reject(RejectReason::kReplayed, header);
  }
  Result<size_t> opened = OpenFrame(datagram, rx_key_, payload_out);
  if (!opened.ok()) return Reject(RejectReason::kAuthFailed, header);
  window_.Accept(header.counter);
  ++counters_.accepted_sealed;
  OpenedFrame f;
  f.kind = OpenedFrame::Kind::kSealed;
  f.header = header;
  f.payload_size = opened.value();
  return f;
}

FrameSealer::FrameSealer(Direction direction, uint64_t device_id, const SessionKey& tx_key,
                         uint64_t next_counter)
    : direction_(direction), device_id_(device_id), tx_key_(tx_key), next_counter_(next_counter) {}

Result<size_t> FrameSealer::Seal(std::span<const uint8_t> payload, std::span<uint8_t> out) {
  if (payload.size() > kMaxSealedPayloadBytes) {
    return Status(StatusCode::kOutOfRange, "sealer: payload too large for one datagram");
  }
  if (next_counter_ == 0 || next_counter_ == UINT64_MAX) {
    return Status(StatusCode::kResourceExhausted, "sealer: counter exhausted or not set");
  }
  FrameHeader header;
  header.flags = kFlagSealed | (direction_ == Direction::kDownlink ? kFlagDownlink : 0);
  header.device_id = device_id_;
  header.counter = next_counter_;
  Result<size_t> sealed = SealFrame(header, payload, tx_key_, out);
  if (sealed.ok()) ++next_counter_;
  return sealed;
}

namespace {

Result<size_t> UnsealedFrame(const FrameHeader& header, std::span<const uint8_t> payload, std::span<uint8_t> out) {
  if (payload.size() > kMaxDatagramBytes - kFrameHeaderBytes) {
    return Status(StatusCode::kOutOfRange, "sealer: payload too large for one datagram");
  }
  const size_t total = kFrameHeaderBytes + payload.size();
  if (out.size() < total) return Status(StatusCode::kResourceExhausted, "sealer: output too small");
  Status st = EncodeFrameHeader(header, out);
  if (!st.ok()) return st;
  if (!payload.empty()) std::memmove(out.data() + kFrameHeaderBytes, payload.data(), payload.size());
  return total;
}

}  // namespace

Result<size_t> EncodeChallengeFrame(uint64_t device_id, std::span<const uint8_t> payload, std::span<uint8_t> out) {
  FrameHeader header;
  header.flags = kFlagHello | kFlagDownlink;
  header.device_id = device_id;
  header.counter = 0;
  return UnsealedFrame(header, payload, out);
}

Result<size_t> FrameSealer::Hello(std::span<const uint8_t> payload, std::span<uint8_t> out) {
  if (direction_ != Direction::kUplink) {
    return Status(StatusCode::kFailedPrecondition, "sealer: hello is uplink only");
  }
  if (next_counter_ == 0 || next_counter_ == UINT64_MAX) {
    return Status(StatusCode::kResourceExhausted, "sealer: counter exhausted or not set");
  }
  FrameHeader header;
  header.flags = kFlagHello;
  header.device_id = device_id_;
  header.counter = next_counter_;
  Result<size_t> n = UnsealedFrame(header, payload, out);
  if (n.ok()) ++next_counter_;
  return n;
}

}  // namespace uwb
