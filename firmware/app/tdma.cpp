#include "firmware/app/tdma.h"

namespace uwb {
namespace {

int64_t Divider(const TdmaSchedule& s) { return s.frame_divider <= 1 ? 1 : int64_t{s.frame_divider}; }
int64_t Offset(const TdmaSchedule& s) { return s.frame_divider <= 1 ? 0 : int64_t{s.frame_offset} % Divider(s); }

}  // namespace

int64_t NextSlotStartNs(const TdmaSchedule& s, int64_t now_ns) {
  const int64_t period = int64_t{s.superframe_period_us} * 1000;
  const int64_t offset = int64_t{s.slot_index} * s.slot_length_us * 1000;
  if (period <= 0) return now_ns;
  // First superframe k >= 0 whose slot starts at or after now.
  int64_t k = 0;
  if (now_ns > offset) k = (now_ns - offset + period - 1) / period;
  // Then the first of those the divider lets this board use.
  const int64_t d = Divider(s);
  k += ((Offset(s) - k % d) % d + d) % d;
  return k * period + offset;
}

bool InsideOwnSlot(const TdmaSchedule& s, int64_t t_ns, int64_t duration_ns) {
  const int64_t period = int64_t{s.superframe_period_us} * 1000;
  if (period <= 0 || t_ns < 0) return false;
  if ((t_ns / period) % Divider(s) != Offset(s)) return false;
  const int64_t offset = int64_t{s.slot_index} * s.slot_length_us * 1000;
  const int64_t in = t_ns % period - offset;
  return in >= 0 && in + duration_ns <= int64_t{s.slot_length_us} * 1000;
}

// A preamble before the first RMARKER and a tail after the last, us.
constexpr uint32_t kFrameUs = 200;

uint32_t ExchangeDurationUs(RangingMethod method, const TwrTiming& t, size_t anchors) {
  const uint32_t n = anchors < 1 ? 1u : static_cast<uint32_t>(anchors);
  switch (method) {
    case RangingMethod::kOneToManyDsTwr:
      return kFrameUs + t.first_reply_us + t.final_gap_us + (n - 1) * t.slot_spacing_us;
    case RangingMethod::kSsTwr:
      return n * (kFrameUs + t.first_reply_us + t.rx_tail_us);
    case RangingMethod::kDsTwr:
      return n * (kFrameUs + t.first_reply_us + t.ds_final_reply_us + t.report_timeout_us);
  }
  return 0;
}

size_t MaxAnchorsForSlot(RangingMethod method, const TwrTiming& t, uint32_t slot_length_us) {
  const double slot_us = double(slot_length_us);
  double n = 0;
  switch (method) {
    case RangingMethod::kOneToManyDsTwr:
      n = (slot_us - kFrameUs - t.first_reply_us - t.final_gap_us) / t.slot_spacing_us + 1;
      break;
    case RangingMethod::kSsTwr:
      n = slot_us / (kFrameUs + t.first_reply_us + t.rx_tail_us);
      break;
    case RangingMethod::kDsTwr:
      n = slot_us / (kFrameUs + t.first_reply_us + t.ds_final_reply_us + t.report_timeout_us);
      break;
  }
  if (n < 1) return 1;
  return n > double(kMaxPollAnchors) ? kMaxPollAnchors : static_cast<size_t>(n);
}

}  // namespace uwb
