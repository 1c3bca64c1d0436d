// Anchor against a scripted fake radio: polls in, responses out, with exact timestamps.
#include "firmware/app/anchor_responder.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/ranging/twr.h"
#include "firmware/app/fake_radio_testutil.h"
#include "firmware/app/twr_timing.h"

namespace uwb {
namespace {

using testing::FakeRadio;

constexpr uint16_t kMe = 3;
constexpr uint16_t kTag = 0x0101;

class AnchorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    radio_.tx_antd = 16400;
    anchor_.Start(AnchorResponder::Settings{kMe, 0xDECA, 16400});
    radio_.now_ticks = kDeviceTimeWrap - 1000;  // straddle the wrap
  }
  void Receive(const std::vector<uint8_t>& bytes, uint64_t rx_ts) {
    radio_.SetRxFrame(bytes, rx_ts);
    radio_.now_ticks = WrapDeviceTime(rx_ts + UsToDeviceTicks(60));
    radio_.listening = false;
    anchor_.OnEvent(hal::RadioEvent::kPacketReceived);
  }
  std::vector<uint8_t> Poll(uint16_t dst, const std::vector<uint16_t>& slots, uint8_t round,
                            uint16_t pan = 0xDECA) {
    PollPayload p;
    p.round = round;
    p.flags = kPollFlagDoubleSided | (slots.empty() ? 0 : kPollFlagOneToMany);
    p.first_reply_us = 400;
    p.slot_spacing_us = 250;
    p.count = uint8_t(slots.size());
    for (size_t i = 0; i < slots.size(); ++i) p.anchors[i] = slots[i];
    std::array<uint8_t, 128> buf{};
    const size_t n = EncodePoll(MacHeader{1, pan, dst, kTag}, p, buf).value();
    return {buf.begin(), buf.begin() + long(n)};
  }
  std::vector<uint8_t> Final(uint16_t dst, uint8_t round, uint8_t flags) {
    std::array<uint8_t, 128> buf{};
    const size_t n = EncodeFinal(MacHeader{2, 0xDECA, dst, kTag}, FinalPayload{round, flags}, buf).value();
    return {buf.begin(), buf.begin() + long(n)};
  }
  TwrFrame LastSent() {
    TwrFrame f;
    EXPECT_TRUE(DecodeTwrFrame(radio_.sent.back().bytes, &f).ok());
    return f;
  }

  FakeRadio radio_;
  AnchorResponder anchor_{&radio_};
};

TEST_F(AnchorTest, AnswersItsSlotWithTheActualTruncatedTxTimestamp) {
  const uint64_t poll_rx = WrapDeviceTime(kDeviceTimeWrap - 777);
  Receive(Poll(kBroadcastAddress, {2, kMe, 4}, 9), poll_rx);
  ASSERT_EQ(radio_.sent.size(), 1u);
  const auto& tx = radio_.sent.back();
  ASSERT_TRUE(tx.request.delayed);
  EXPECT_TRUE(tx.request.rx_after_tx);
  EXPECT_EQ(tx.request.tx_time_ticks, DeviceTimeAdd(poll_rx, UsToDeviceTicks(400 + 250)));
  const TwrFrame f = LastSent();
  ASSERT_EQ(f.function, TwrFunction::kResponse);
  EXPECT_EQ(f.mac.dst, kTag);
  EXPECT_EQ(f.mac.src, kMe);
  EXPECT_EQ(f.response.round, 9);
  EXPECT_EQ(f.response.poll_rx_by_anchor, poll_rx);
  // The reported TX time is what the radio really stamps: low 9 bits dropped + TX antenna delay.
  EXPECT_EQ(f.response.response_tx_by_anchor, tx.timestamp);
  EXPECT_EQ(f.response.response_tx_by_anchor, DelayedTxTimestamp(tx.request.tx_time_ticks, 16400));
  EXPECT_FALSE(f.response.prev_final_valid);
}

TEST_F(AnchorTest, IgnoresPollsNotForIt) {
  Receive(Poll(kBroadcastAddress, {2, 4, 5}, 1), 1000000);
  Receive(Poll(7, {}, 1), 2000000);                      // unicast to another anchor
  Receive(Poll(kMe, {}, 1, /*pan=*/0x1234), 3000000);    // other PAN
  auto bad = Poll(kMe, {}, 1);
  bad.pop_back();
  Receive(bad, 4000000);                                 // corrupt
  EXPECT_TRUE(radio_.sent.empty());
  EXPECT_EQ(anchor_.counters().ignored_frames, 3u);
  EXPECT_EQ(anchor_.counters().bad_frames, 1u);
  EXPECT_TRUE(radio_.listening);  // always back to listening
}

TEST_F(AnchorTest, PiggybacksThePreviousFinalOnTheNextResponse) {
  Receive(Poll(kBroadcastAddress, {kMe}, 1), 10'000'000);
  const uint64_t final_rx = 10'000'000 + UsToDeviceTicks(1000);
  Receive(Final(kBroadcastAddress, 1, 0), final_rx);
  EXPECT_EQ(radio_.sent.size(), 1u);  // no report for a one-to-many final
  EXPECT_EQ(anchor_.counters().finals, 1u);
  Receive(Poll(kBroadcastAddress, {kMe}, 2), 900'000'000);
  const TwrFrame f = LastSent();
  EXPECT_EQ(f.response.round, 2);
  EXPECT_TRUE(f.response.prev_final_valid);
  EXPECT_EQ(f.response.prev_round, 1);
  EXPECT_EQ(f.response.prev_final_rx_by_anchor, final_rx);
  // A final for a round it did not answer is counted and ignored.
  Receive(Final(kBroadcastAddress, 77, 0), 950'000'000);
  EXPECT_EQ(anchor_.counters().unknown_finals, 1u);
  Receive(Poll(kBroadcastAddress, {kMe}, 3), 990'000'000);
  EXPECT_FALSE(LastSent().response.prev_final_valid);
}

TEST_F(AnchorTest, UnicastDsFinalIsAnsweredWithAReport) {
  Receive(Poll(kMe, {}, 5), 50'000'000);
  ASSERT_EQ(radio_.sent.size(), 1u);
  EXPECT_EQ(radio_.sent[0].request.tx_time_ticks, DeviceTimeAdd(50'000'000, UsToDeviceTicks(400)));
  const uint64_t final_rx = 50'000'000 + UsToDeviceTicks(900);
  Receive(Final(kMe, 5, kFinalFlagWantReport), final_rx);
  ASSERT_EQ(radio_.sent.size(), 2u);
  const TwrFrame f = LastSent();
  ASSERT_EQ(f.function, TwrFunction::kReport);
  EXPECT_EQ(f.report.round, 5);
  EXPECT_EQ(f.report.final_rx_by_anchor, final_rx);
  EXPECT_FALSE(radio_.sent.back().request.delayed);
}

TEST_F(AnchorTest, LateResponseIsCountedAndListeningResumes) {
  radio_.refuse_next_tx = true;
  Receive(Poll(kMe, {}, 5), 50'000'000);
  EXPECT_TRUE(radio_.sent.empty());
  EXPECT_EQ(anchor_.counters().late_tx, 1u);
  EXPECT_TRUE(radio_.listening);
}

TEST_F(AnchorTest, ManyTagsAreTrackedIndependently) {
  for (uint16_t t = 0; t < 10; ++t) {
    PollPayload p;
    p.round = uint8_t(t);
    p.flags = kPollFlagDoubleSided | kPollFlagOneToMany;
    p.first_reply_us = 400;
    p.count = 1;
    p.anchors[0] = kMe;
    std::array<uint8_t, 128> buf{};
    const size_t n = EncodePoll(MacHeader{1, 0xDECA, kBroadcastAddress, uint16_t(0x200 + t)}, p, buf).value();
    Receive({buf.begin(), buf.begin() + long(n)}, 1'000'000 + t * 1000);
  }
  EXPECT_EQ(anchor_.counters().polls_answered, 10u);
}

}  // namespace
}  // namespace uwb
