// TWR frames on the UWB air interface: an IEEE 802.15.4-style MAC header plus a one-byte function
// code and a fixed little-endian payload per function.
//
//   offset size field
//   0      2    frame control 0x8841 (data frame, PAN ID compression, 16-bit dst and src addresses)
//   2      1    sequence number
//   3      2    destination PAN id
//   5      2    destination short address (0xFFFF = broadcast)
//   7      2    source short address
//   9      1    function code (TwrFunction)
//   10     ...  payload (below)
//
// Payloads (timestamps are 40-bit device ticks, 5 bytes little-endian, in the clock named):
//   kPoll      round u8 | flags u8 (kPollFlag*) | first_reply_us u16 | slot_spacing_us u16 |
//              count u8 | count x anchor short address u16 (the slot order of a one-to-many poll;
//              count = 0 for a unicast poll)
//   kResponse  round u8 | poll_rx_by_anchor 5 | response_tx_by_anchor 5 |
//              prev_round u8 | prev_final_valid u8 | prev_final_rx_by_anchor 5
//              (prev_*: the final of this tag's previous one-to-many round, piggybacked)
//   kFinal     round u8 | flags u8 (kFinalFlagWantReport)
//   kReport    round u8 | final_rx_by_anchor 5
//
// The FCS is appended by the radio. Decoding is strict: the frame control, the length of each
// function's payload (and the anchor count of a poll) must match exactly, else kInvalidArgument.
// Pure functions on caller buffers; no heap; thread-safe.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"

namespace uwb {

inline constexpr uint16_t kMacFrameControl = 0x8841;
inline constexpr uint16_t kBroadcastAddress = 0xFFFF;
inline constexpr size_t kMacHeaderBytes = 9;
inline constexpr size_t kTwrHeaderBytes = kMacHeaderBytes + 1;  // + function code
// Anchors one one-to-many poll can name (keeps the poll under 40 bytes).
inline constexpr size_t kMaxPollAnchors = 12;

enum class TwrFunction : uint8_t {
  kPoll = 0x21,
  kResponse = 0x22,
  kFinal = 0x23,
  kReport = 0x24,
};

inline constexpr uint8_t kPollFlagDoubleSided = 0x01;  // a final follows the response(s)
inline constexpr uint8_t kPollFlagOneToMany = 0x02;    // broadcast poll with a slot list
inline constexpr uint8_t kFinalFlagWantReport = 0x01;  // answer the final with a kReport

struct MacHeader {
  uint8_t seq = 0;
  uint16_t pan = 0;
  uint16_t dst = 0;
  uint16_t src = 0;
};

struct PollPayload {
  uint8_t round = 0;
  uint8_t flags = 0;
  uint16_t first_reply_us = 0;   // poll RX -> first response RMARKER, responder clock, us
  uint16_t slot_spacing_us = 0;  // between consecutive response slots, us
  uint8_t count = 0;             // anchors in `anchors` (0 for a unicast poll)
  std::array<uint16_t, kMaxPollAnchors> anchors{};
};

struct ResponsePayload {
  uint8_t round = 0;
  uint64_t poll_rx_by_anchor = 0;
  uint64_t response_tx_by_anchor = 0;  // ACTUAL TX timestamp (512-tick truncated + TX antenna delay)
  uint8_t prev_round = 0;
  bool prev_final_valid = false;
  uint64_t prev_final_rx_by_anchor = 0;
};

struct FinalPayload {
  uint8_t round = 0;
  uint8_t flags = 0;
};

struct ReportPayload {
  uint8_t round = 0;
  uint64_t final_rx_by_anchor = 0;
};

// A decoded frame: header, function and the payload member that matches `function`.
struct TwrFrame {
  MacHeader mac;
  TwrFunction function = TwrFunction::kPoll;
  PollPayload poll;
  ResponsePayload response;
  FinalPayload final_msg;
  ReportPayload report;
};

// Encoders write the whole frame (without FCS) into `out` and return its length;
// kResourceExhausted if `out` is too small, kInvalidArgument for a poll with count > kMaxPollAnchors.
Result<size_t> EncodePoll(const MacHeader& mac, const PollPayload& p, std::span<uint8_t> out);
Result<size_t> EncodeResponse(const MacHeader& mac, const ResponsePayload& p, std::span<uint8_t> out);
Result<size_t> EncodeFinal(const MacHeader& mac, const FinalPayload& p, std::span<uint8_t> out);
Result<size_t> EncodeReport(const MacHeader& mac, const ReportPayload& p, std::span<uint8_t> out);

// Strict decoder (see the top of the file). On success every field of the matching payload is set.
Status DecodeTwrFrame(std::span<const uint8_t> in, TwrFrame* out);

// Frame sizes without FCS.
constexpr size_t PollFrameBytes(size_t anchors) { return kTwrHeaderBytes + 7 + 2 * anchors; }
inline constexpr size_t kResponseFrameBytes = kTwrHeaderBytes + 18;
inline constexpr size_t kFinalFrameBytes = kTwrHeaderBytes + 2;
inline constexpr size_t kReportFrameBytes = kTwrHeaderBytes + 6;

}  // namespace uwb
