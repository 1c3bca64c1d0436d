#include "firmware/app/twr_frames.h"

namespace uwb {
namespace {

class Writer {
 public:
  explicit Writer(std::span<uint8_t> out) : out_(out) {}
  void U8(uint8_t v) {
    if (pos_ < out_.size()) out_[pos_] = v;
    ++pos_;
  }
  void U16(uint16_t v) {
    U8(static_cast<uint8_t>(v));
    U8(static_cast<uint8_t>(v >> 8));
  }
  void U40(uint64_t v) {
    for (int i = 0; i < 5; ++i) U8(static_cast<uint8_t>(v >> (8 * i)));
  }
  Result<size_t> Done() const {
    if (pos_ > out_.size()) return Status(StatusCode::kResourceExhausted, "frame buffer too small");
    return pos_;
  }

 private:
  std::span<uint8_t> out_;
  size_t pos_ = 0;
};

class Reader {
 public:
  explicit Reader(std::span<const uint8_t> in) : in_(in) {}
  uint8_t U8() { return pos_ < in_.size() ? in_[pos_++] : (pos_++, 0); }
  uint16_t U16() {
    const uint16_t lo = U8();
    return static_cast<uint16_t>(lo | (uint16_t{U8()} << 8));
  }
  uint64_t U40() {
    uint64_t v = 0;
    for (int i = 0; i < 5; ++i) v |= uint64_t{U8()} << (8 * i);
    return v;
  }
  size_t remaining() const { return pos_ >= in_.size() ? 0 : in_.size() - pos_; }
  bool overrun() const { return pos_ > in_.size(); }

 private:
  std::span<const uint8_t> in_;
  size_t pos_ = 0;
};

void WriteMac(Writer& w, const MacHeader& mac, TwrFunction f) {
  w.U16(kMacFrameControl);
  w.U8(mac.seq);
  w.U16(mac.pan);
  w.U16(mac.dst);
  w.U16(mac.src);
  w.U8(static_cast<uint8_t>(f));
}

Status Bad(const char* why) { return Status(StatusCode::kInvalidArgument, why); }

}  // namespace

Result<size_t> EncodePoll(const MacHeader& mac, const PollPayload& p, std::span<uint8_t> out) {
  if (p.count > kMaxPollAnchors) return Bad("too many anchors in poll");
  Writer w(out);
  WriteMac(w, mac, TwrFunction::kPoll);
  w.U8(p.round);
  w.U8(p.flags);
  w.U16(p.first_reply_us);
  w.U16(p.slot_spacing_us);
  w.U8(p.count);
  for (size_t i = 0; i < p.count; ++i) w.U16(p.anchors[i]);
  return w.Done();
}

Result<size_t> EncodeResponse(const MacHeader& mac, const ResponsePayload& p,
                              std::span<uint8_t> out) {
  Writer w(out);
  WriteMac(w, mac, TwrFunction::kResponse);
  w.U8(p.round);
  w.U40(p.poll_rx_by_anchor);
  w.U40(p.response_tx_by_anchor);
  w.U8(p.prev_round);
  w.U8(p.prev_final_valid ? 1 : 0);
  w.U40(p.prev_final_rx_by_anchor);
  return w.Done();
}

Result<size_t> EncodeFinal(const MacHeader& mac, const FinalPayload& p, std::span<uint8_t> out) {
  Writer w(out);
  WriteMac(w, mac, TwrFunction::kFinal);
  w.U8(p.round);
  w.U8(p.flags);
  return w.Done();
}

Result<size_t> EncodeReport(const MacHeader& mac, const ReportPayload& p, std::span<uint8_t> out) {
  Writer w(out);
  WriteMac(w, mac, TwrFunction::kReport);
  w.U8(p.round);
  w.U40(p.final_rx_by_anchor);
  return w.Done();
}

Status DecodeTwrFrame(std::span<const uint8_t> in, TwrFrame* out) {
  if (in.size() < kTwrHeaderBytes) return Bad("frame shorter than the MAC header");
  Reader r(in);
  if (r.U16() != kMacFrameControl) return Bad("unexpected frame control");
  TwrFrame f;
  f.mac.seq = r.U8();
  f.mac.pan = r.U16();
  f.mac.dst = r.U16();
  f.mac.src = r.U16();
  const uint8_t code = r.U8();
  switch (code) {
    case static_cast<uint8_t>(TwrFunction::kPoll): {
      f.function = TwrFunction::kPoll;
      if (r.remaining() < 7) return Bad("poll payload truncated");
      f.poll.round = r.U8();
      f.poll.flags = r.U8();
      f.poll.first_reply_us = r.U16();
      f.poll.slot_spacing_us = r.U16();
      f.poll.count = r.U8();
      if (f.poll.count > kMaxPollAnchors) return Bad("poll names too many anchors");
      if (r.remaining() != 2u * f.poll.count) return Bad("poll length does not match its count");
      for (size_t i = 0; i < f.poll.count; ++i) f.poll.anchors[i] = r.U16();
      if ((f.poll.flags & ~(kPollFlagDoubleSided | kPollFlagOneToMany)) != 0) {
        return Bad("unknown poll flags");
      }
      break;
    }
    case static_cast<uint8_t>(TwrFunction::kResponse):
      f.function = TwrFunction::kResponse;
      if (r.remaining() != kResponseFrameBytes - kTwrHeaderBytes) return Bad("bad response length");
      f.response.round = r.U8();
      f.response.poll_rx_by_anchor = r.U40();
      f.response.response_tx_by_anchor = r.U40();
      f.response.prev_round = r.U8();
      {
        const uint8_t valid = r.U8();
        if (valid > 1) return Bad("bad response flag");
        f.response.prev_final_valid = valid == 1;
      }
      f.response.prev_final_rx_by_anchor = r.U40();
      break;
    case static_cast<uint8_t>(TwrFunction::kFinal):
      f.function = TwrFunction::kFinal;
      if (r.remaining() != kFinalFrameBytes - kTwrHeaderBytes) return Bad("bad final length");
      f.final_msg.round = r.U8();
      f.final_msg.flags = r.U8();
      if ((f.final_msg.flags & ~kFinalFlagWantReport) != 0) return Bad("unknown final flags");
      break;
    case static_cast<uint8_t>(TwrFunction::kReport):
      f.function = TwrFunction::kReport;
      if (r.remaining() != kReportFrameBytes - kTwrHeaderBytes) return Bad("bad report length");
      f.report.round = r.U8();
      f.report.final_rx_by_anchor = r.U40();
      break;
    default:
      return Bad("unknown function code");
  }
  if (r.overrun()) return Bad("frame truncated");
  *out = f;
  return Status::Ok();
}

}  // namespace uwb
