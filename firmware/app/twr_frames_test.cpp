#include "firmware/app/twr_frames.h"

#include <gtest/gtest.h>

#include <array>
#include <vector>

namespace uwb {
namespace {

std::vector<uint8_t> Bytes(const Result<size_t>& n, const std::array<uint8_t, 128>& buf) {
  EXPECT_TRUE(n.ok());
  return std::vector<uint8_t>(buf.begin(), buf.begin() + static_cast<long>(n.value()));
}

TEST(TwrFrames, PollRoundTripsWithHeaderLayout) {
  std::array<uint8_t, 128> buf{};
  PollPayload p;
  p.round = 7;
  p.flags = kPollFlagDoubleSided | kPollFlagOneToMany;
  p.first_reply_us = 400;
  p.slot_spacing_us = 250;
  p.count = 3;
  p.anchors = {2, 3, 0x1234};
  const MacHeader mac{9, 0xDECA, kBroadcastAddress, 0x0101};
  auto bytes = Bytes(EncodePoll(mac, p, buf), buf);
  ASSERT_EQ(bytes.size(), PollFrameBytes(3));
  EXPECT_EQ(bytes[0], 0x41);  // frame control 0x8841, little-endian
  EXPECT_EQ(bytes[1], 0x88);
  EXPECT_EQ(bytes[2], 9);
  EXPECT_EQ(bytes[3], 0xCA);
  EXPECT_EQ(bytes[5], 0xFF);
  EXPECT_EQ(bytes[7], 0x01);
  EXPECT_EQ(bytes[9], static_cast<uint8_t>(TwrFunction::kPoll));
  TwrFrame f;
  ASSERT_TRUE(DecodeTwrFrame(bytes, &f).ok());
  EXPECT_EQ(f.function, TwrFunction::kPoll);
  EXPECT_EQ(f.mac.seq, 9);
  EXPECT_EQ(f.mac.pan, 0xDECA);
  EXPECT_EQ(f.mac.dst, kBroadcastAddress);
  EXPECT_EQ(f.mac.src, 0x0101);
  EXPECT_EQ(f.poll.round, 7);
  EXPECT_EQ(f.poll.flags, p.flags);
  EXPECT_EQ(f.poll.first_reply_us, 400);
  EXPECT_EQ(f.poll.slot_spacing_us, 250);
  ASSERT_EQ(f.poll.count, 3);
  EXPECT_EQ(f.poll.anchors[2], 0x1234);
}

TEST(TwrFrames, ResponseFinalReportRoundTrip40BitTimestamps) {
  std::array<uint8_t, 128> buf{};
  const MacHeader mac{1, 0xDECA, 0x0101, 2};
  ResponsePayload r;
  r.round = 200;
  r.poll_rx_by_anchor = 0xFFFFFFFFFFull;
  r.response_tx_by_anchor = 0x123456789Aull;
  r.prev_round = 199;
  r.prev_final_valid = true;
  r.prev_final_rx_by_anchor = 0x0000000001ull;
  auto rb = Bytes(EncodeResponse(mac, r, buf), buf);
  ASSERT_EQ(rb.size(), kResponseFrameBytes);
  TwrFrame f;
  ASSERT_TRUE(DecodeTwrFrame(rb, &f).ok());
  EXPECT_EQ(f.function, TwrFunction::kResponse);
  EXPECT_EQ(f.response.poll_rx_by_anchor, r.poll_rx_by_anchor);
  EXPECT_EQ(f.response.response_tx_by_anchor, r.response_tx_by_anchor);
  EXPECT_EQ(f.response.prev_round, 199);
  EXPECT_TRUE(f.response.prev_final_valid);
  EXPECT_EQ(f.response.prev_final_rx_by_anchor, 1u);

  auto fb = Bytes(EncodeFinal(mac, FinalPayload{5, kFinalFlagWantReport}, buf), buf);
  ASSERT_TRUE(DecodeTwrFrame(fb, &f).ok());
  EXPECT_EQ(f.function, TwrFunction::kFinal);
  EXPECT_EQ(f.final_msg.round, 5);
  EXPECT_EQ(f.final_msg.flags, kFinalFlagWantReport);

  auto pb = Bytes(EncodeReport(mac, ReportPayload{6, 0xABCDEF0123ull}, buf), buf);
  ASSERT_TRUE(DecodeTwrFrame(pb, &f).ok());
  EXPECT_EQ(f.function, TwrFunction::kReport);
  EXPECT_EQ(f.report.final_rx_by_anchor, 0xABCDEF0123ull);
}

TEST(TwrFrames, EveryTruncationAndAnyExtraByteIsRejected) {
  std::array<uint8_t, 128> buf{};
  const MacHeader mac{1, 0xDECA, 0x0101, 2};
  std::vector<std::vector<uint8_t>> frames;
  PollPayload p;
  p.count = 2;
  frames.push_back(Bytes(EncodePoll(mac, p, buf), buf));
  frames.push_back(Bytes(EncodeResponse(mac, ResponsePayload{}, buf), buf));
  frames.push_back(Bytes(EncodeFinal(mac, FinalPayload{}, buf), buf));
  frames.push_back(Bytes(EncodeReport(mac, ReportPayload{}, buf), buf));
  for (const auto& full : frames) {
    TwrFrame f;
    ASSERT_TRUE(DecodeTwrFrame(full, &f).ok());
    for (size_t n = 0; n < full.size(); ++n) {
      std::vector<uint8_t> cut(full.begin(), full.begin() + static_cast<long>(n));
      EXPECT_FALSE(DecodeTwrFrame(cut, &f).ok()) << "length " << n;
    }
    auto longer = full;
    longer.push_back(0);
    EXPECT_FALSE(DecodeTwrFrame(longer, &f).ok());
  }
}

TEST(TwrFrames, CorruptFieldsAreRejected) {
  std::array<uint8_t, 128> buf{};
  const MacHeader mac{1, 0xDECA, 0x0101, 2};
  auto resp = Bytes(EncodeResponse(mac, ResponsePayload{}, buf), buf);
  TwrFrame f;
  auto bad_fc = resp;
  bad_fc[0] ^= 0x01;
  EXPECT_FALSE(DecodeTwrFrame(bad_fc, &f).ok());
  auto bad_fn = resp;
  bad_fn[9] = 0x7F;
  EXPECT_FALSE(DecodeTwrFrame(bad_fn, &f).ok());
  auto bad_flag = resp;
  bad_flag[kTwrHeaderBytes + 12] = 2;  // prev_final_valid must be 0 or 1
  EXPECT_FALSE(DecodeTwrFrame(bad_flag, &f).ok());

  PollPayload p;
  p.count = 2;
  auto poll = Bytes(EncodePoll(mac, p, buf), buf);
  poll[kTwrHeaderBytes + 6] = 3;  // count says 3, two addresses follow
  EXPECT_FALSE(DecodeTwrFrame(poll, &f).ok());
  p.count = kMaxPollAnchors + 1;
  EXPECT_FALSE(EncodePoll(mac, p, buf).ok());
  std::array<uint8_t, 8> tiny{};
  EXPECT_EQ(EncodeFinal(mac, FinalPayload{}, tiny).status().code(), StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace uwb
