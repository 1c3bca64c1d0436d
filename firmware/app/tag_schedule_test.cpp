// TagScheduleFromProto (the per-tag slot, rate and anchor set checked against the running config),
// TagScheduleAckOf, the TDMA frame divider / offset and MaxAnchorsForSlot.
#include "firmware/app/tag_schedule.h"

#include <gtest/gtest.h>

#include <array>
#include <string>

#include "core/protocol/frame_seal.h"
#include "firmware/app/tdma.h"

namespace uwb {
namespace {

constexpr int64_t kMs = 1'000'000;

// Revision 7: anchors 0x0101..0x010A, one-to-many, 100 ms superframe of 20 slots of 5 ms.
BoardConfig Running() {
  BoardConfig c;
  c.revision = 7;
  c.anchor_count = 10;
  for (uint16_t i = 0; i < 10; ++i) c.anchors[i] = AnchorEntry{uint16_t(0x0101 + i), float(i), 0, 2, 16385, 0};
  c.method = RangingMethod::kOneToManyDsTwr;
  c.schedule = TdmaSchedule{100000, 0, 20, 5000, 0, 0, 0};
  return c;
}

// Slot 17 of 40 (2.5 ms), divider 10 offset 7, anchors 0x0105, 0x0101, 0x0103 in that order.
uwb_v1_TagSchedule Good() {
  uwb_v1_TagSchedule t = uwb_v1_TagSchedule_init_zero;
  t.config_revision = 7;
  t.sequence = 3;
  t.has_schedule = true;
  t.schedule = uwb_v1_RangingSchedule{uwb_v1_RangingMethod_RANGING_METHOD_ONE_TO_MANY_DS_TWR,
                                      100000, 17, 40, 2500, 2.0f, 10, 7};
  const uint32_t ids[] = {0x0105, 0x0101, 0x0103};
  for (uint32_t id : ids) t.anchors[t.anchors_count++] = uwb_v1_AnchorConfig{id, 0, 0, 0, 0, 0};
  return t;
}

Status Check(const uwb_v1_TagSchedule& t, TagScheduleConfig* out = nullptr) {
  TagScheduleConfig sink;
  return TagScheduleFromProto(t, Running(), TwrTiming{}, out != nullptr ? out : &sink);
}

TEST(TagScheduleFromProto, AGoodScheduleGivesTheSlotTheRateAndTableIndicesInPollOrder) {
  TagScheduleConfig c;
  ASSERT_TRUE(Check(Good(), &c).ok());
  EXPECT_EQ(c.config_revision, 7u);
  EXPECT_EQ(c.sequence, 3u);
  EXPECT_EQ(c.schedule, (TdmaSchedule{100000, 17, 40, 2500, 2.0f, 10, 7}));
  ASSERT_EQ(c.anchor_count, 3);
  EXPECT_EQ(c.anchors[0], 4);  // 0x0105
  EXPECT_EQ(c.anchors[1], 0);
  EXPECT_EQ(c.anchors[2], 2);
  // The method may be left unspecified (= the ConfigPush's).
  uwb_v1_TagSchedule t = Good();
  t.schedule.method = uwb_v1_RangingMethod_RANGING_METHOD_UNSPECIFIED;
  EXPECT_TRUE(Check(t).ok());
}

TEST(TagScheduleFromProto, AnEmptySetIsTheWholeTable) {
  uwb_v1_TagSchedule t = Good();
  t.anchors_count = 0;
  TagScheduleConfig c;
  ASSERT_TRUE(Check(t, &c).ok());
  EXPECT_EQ(c.anchor_count, 0);
}

TEST(TagScheduleFromProto, AnotherRevisionIsStale) {
  uwb_v1_TagSchedule t = Good();
  t.config_revision = 6;
  TagScheduleConfig c;
  c.sequence = 99;
  const Status s = Check(t, &c);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_STREQ(s.message(), "config_revision: not the running config");
  EXPECT_EQ(ConfigResultOf(s), uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_EQ(c.sequence, 99u) << "written although refused";
  t.config_revision = 8;
  EXPECT_EQ(Check(t).code(), StatusCode::kFailedPrecondition);
  // A factory-new tag (no config) runs no revision at all.
  TagScheduleConfig sink;
  t.config_revision = 0;
  EXPECT_EQ(TagScheduleFromProto(t, BoardConfig{}, TwrTiming{}, &sink).code(), StatusCode::kFailedPrecondition);
}

TEST(TagScheduleFromProto, EveryBadFieldIsInvalidAndNamed) {
  struct Case {
    const char* what;
    void (*mutate)(uwb_v1_TagSchedule*);
    const char* detail;
  };
  const Case cases[] = {
      {"no schedule", [](uwb_v1_TagSchedule* t) { t->has_schedule = false; }, "schedule: missing"},
      {"slot beyond the slot count", [](uwb_v1_TagSchedule* t) { t->schedule.slot_index = 40; },
       "schedule.slot_index: >= slot_count"},
      {"slots beyond the superframe", [](uwb_v1_TagSchedule* t) { t->schedule.slot_length_us = 2501; },
       "schedule.slot_length_us: slots exceed the superframe"},
      {"divider 0", [](uwb_v1_TagSchedule* t) { t->schedule.frame_divider = 0, t->schedule.frame_offset = 0; },
       "schedule.frame_divider: must be 1..100"},
      {"divider 101", [](uwb_v1_TagSchedule* t) { t->schedule.frame_divider = 101; },
       "schedule.frame_divider: must be 1..100"},
      {"offset = divider", [](uwb_v1_TagSchedule* t) { t->schedule.frame_offset = 10; },
       "schedule.frame_offset: must be < frame_divider"},
      {"offset with divider 1", [](uwb_v1_TagSchedule* t) { t->schedule.frame_divider = 1; },
       "schedule.frame_offset: must be < frame_divider"},
      {"another method", [](uwb_v1_TagSchedule* t) { t->schedule.method = uwb_v1_RangingMethod_RANGING_METHOD_SS_TWR; },
       "schedule.method: differs from the ConfigPush's"},
      {"another superframe", [](uwb_v1_TagSchedule* t) { t->schedule.superframe_period_us = 200000; },
       "schedule.superframe_period_us: differs from the ConfigPush's"},
      {"anchor not in the table", [](uwb_v1_TagSchedule* t) { t->anchors[1].id = 0x0201; },
       "anchors.id: not in the anchor table"},
      {"anchor id 0", [](uwb_v1_TagSchedule* t) { t->anchors[1].id = 0; }, "anchors.id: not in the anchor table"},
      {"anchor id beyond 16 bits", [](uwb_v1_TagSchedule* t) { t->anchors[1].id = 0x10101; },
       "anchors.id: not in the anchor table"},
      {"duplicate anchor", [](uwb_v1_TagSchedule* t) { t->anchors[2].id = 0x0105; }, "anchors.id: duplicate"},
      {"more than 8", [](uwb_v1_TagSchedule* t) { t->anchors_count = 9; }, "anchors: more than 8"},
      // 2.5 ms one-to-many fits 7 anchors; 8 are valid ids but do not fit.
      {"more than the slot fits",
       [](uwb_v1_TagSchedule* t) {
         t->anchors_count = 8;
         for (uint32_t i = 0; i < 8; ++i) t->anchors[i].id = 0x0101 + i;
       },
       "anchors: more than the slot fits"},
  };
  for (const Case& c : cases) {
    uwb_v1_TagSchedule t = Good();
    c.mutate(&t);
    TagScheduleConfig out;
    out.sequence = 99;
    const Status s = Check(t, &out);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.what;
    EXPECT_STREQ(s.message(), c.detail) << c.what;
    EXPECT_EQ(out.sequence, 99u) << c.what << ": written although refused";
    EXPECT_LT(std::string(s.message()).size(), sizeof(uwb_v1_TagScheduleAck{}.error_detail)) << c.what;
  }
  // 7 anchors fit the 2.5 ms slot.
  uwb_v1_TagSchedule t = Good();
  t.anchors_count = 7;
  for (uint32_t i = 0; i < 7; ++i) t.anchors[i].id = 0x0101 + i;
  EXPECT_TRUE(Check(t).ok());
}

TEST(TagScheduleAckOf, CarriesTheSequenceTheResultAndTheDetail) {
  const uwb_v1_TagScheduleAck ok = TagScheduleAckOf(3000000001u, Status::Ok());
  EXPECT_EQ(ok.sequence, 3000000001u);
  EXPECT_EQ(ok.result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_STREQ(ok.error_detail, "");
  const uwb_v1_TagScheduleAck bad = TagScheduleAckOf(4, Status(StatusCode::kInvalidArgument, "anchors.id: duplicate"));
  EXPECT_EQ(bad.result, uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_STREQ(bad.error_detail, "anchors.id: duplicate");
  const std::string long_detail(100, 'x');
  const uwb_v1_TagScheduleAck cut = TagScheduleAckOf(5, Status(StatusCode::kFailedPrecondition, long_detail.c_str()));
  EXPECT_EQ(cut.result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_EQ(std::string(cut.error_detail), long_detail.substr(0, sizeof(cut.error_detail) - 1));
}

TEST(TagScheduleWire, TheLargestTagScheduleFitsOneDatagramAndRoundTrips) {
  uwb_v1_TagSchedule t = uwb_v1_TagSchedule_init_zero;
  t.config_revision = 0xFFFFFFFFu;
  t.sequence = 0xFFFFFFFFu;
  t.has_schedule = true;
  t.schedule = uwb_v1_RangingSchedule{uwb_v1_RangingMethod_RANGING_METHOD_ONE_TO_MANY_DS_TWR, 10'000'000,
                                      0xFFFFFFFFu, 0xFFFFFFFFu, 0xFFFFFFFFu, 999.5f, 100, 99};
  t.anchors_count = kMaxScheduleAnchors;
  for (uint32_t i = 0; i < kMaxScheduleAnchors; ++i) {
    t.anchors[i] = uwb_v1_AnchorConfig{0xFFF0 - i, -9999.5f, -9999.25f, -9999.125f, 65535, -9.5f};
  }
  std::array<uint8_t, kMaxTagScheduleBytes> buf{};
  const Result<size_t> n = EncodeTagSchedule(t, buf);
  ASSERT_TRUE(n.ok());
  EXPECT_GE(n.value(), 250u) << "the maximal schedule is not maximal";
  RecordProperty("max_tag_schedule_bytes", int(n.value()));
  static_assert(kMaxTagScheduleBytes == 329, "update docs/protocol.md (largest TagSchedule) with this test");
  static_assert(kMaxTagScheduleBytes + 3 + 3 <= kMaxSealedPayloadBytes);
  uwb_v1_TagSchedule back;
  ASSERT_TRUE(DecodeTagSchedule(std::span<const uint8_t>(buf.data(), n.value()), &back).ok());
  EXPECT_EQ(back.anchors_count, kMaxScheduleAnchors);
  EXPECT_EQ(back.schedule.frame_offset, 99u);
  EXPECT_FALSE(DecodeTagSchedule(std::span<const uint8_t>(buf.data(), n.value() - 1), &back).ok());
}

// Divider d, offset o: the slot of superframe k = floor(t / period) is used only when k % d == o.
TEST(TdmaFrameDivider, TheSlotIsUsedOnlyInTheSuperframesOfTheOffset) {
  TdmaSchedule s{100000, 3, 10, 10000, 0, 10, 7};
  EXPECT_EQ(NextSlotStartNs(s, 0), 730 * kMs);
  EXPECT_EQ(NextSlotStartNs(s, 730 * kMs), 730 * kMs);
  EXPECT_EQ(NextSlotStartNs(s, 730 * kMs + 1), 1730 * kMs);
  EXPECT_EQ(NextSlotStartNs(s, 1000 * kMs), 1730 * kMs);
  EXPECT_TRUE(InsideOwnSlot(s, 730 * kMs, 10 * kMs));
  EXPECT_TRUE(InsideOwnSlot(s, 2730 * kMs, 10 * kMs));
  EXPECT_FALSE(InsideOwnSlot(s, 630 * kMs, 1 * kMs)) << "slot 3 of superframe 6";
  EXPECT_FALSE(InsideOwnSlot(s, 830 * kMs, 1 * kMs)) << "slot 3 of superframe 8";
  EXPECT_FALSE(InsideOwnSlot(s, 735 * kMs, 6 * kMs)) << "runs past the slot";
  // Over 100 superframes: exactly the 10 with k % 10 == 7, one slot start each.
  int64_t t = 0;
  int used = 0;
  for (;;) {
    t = NextSlotStartNs(s, t);
    if (t >= 10'000 * kMs) break;
    const int64_t k = t / (100 * kMs);
    EXPECT_EQ(k % 10, 7) << t;
    EXPECT_EQ(t - k * 100 * kMs, 30 * kMs);
    EXPECT_TRUE(InsideOwnSlot(s, t, 10 * kMs));
    ++used;
    ++t;
  }
  EXPECT_EQ(used, 10);
  // Divider 0 and 1 (offset 0): every superframe, as before adaptive rates.
  for (uint32_t d : {0u, 1u}) {
    s.frame_divider = d;
    s.frame_offset = 0;
    EXPECT_EQ(NextSlotStartNs(s, 0), 30 * kMs);
    EXPECT_EQ(NextSlotStartNs(s, 30 * kMs + 1), 130 * kMs);
    EXPECT_TRUE(InsideOwnSlot(s, 630 * kMs, 10 * kMs));
  }
  // Divider 100 offset 0 (the slowest): superframes 0, 100, 200.
  s.frame_divider = 100;
  EXPECT_EQ(NextSlotStartNs(s, 0), 30 * kMs);
  EXPECT_EQ(NextSlotStartNs(s, 31 * kMs), 10'030 * kMs);
}

TEST(MaxAnchorsForSlot, OneToManyFitsWhatTheHeaderSays) {
  EXPECT_EQ(MaxAnchorsForSlot(RangingMethod::kOneToManyDsTwr, TwrTiming{}, 2500), 7u);
  EXPECT_EQ(MaxAnchorsForSlot(RangingMethod::kOneToManyDsTwr, TwrTiming{}, 3000), 9u);
  EXPECT_EQ(MaxAnchorsForSlot(RangingMethod::kOneToManyDsTwr, TwrTiming{}, 500), 1u);
  EXPECT_EQ(MaxAnchorsForSlot(RangingMethod::kOneToManyDsTwr, TwrTiming{}, 100000), kMaxPollAnchors);
}

TEST(ExchangeDurationUs, IsTheInverseOfMaxAnchorsForSlot) {
  EXPECT_EQ(ExchangeDurationUs(RangingMethod::kOneToManyDsTwr, TwrTiming{}, 6), 200u + 400 + 300 + 5 * 250);
  for (RangingMethod m : {RangingMethod::kOneToManyDsTwr, RangingMethod::kSsTwr, RangingMethod::kDsTwr}) {
    for (size_t n = 1; n < kMaxPollAnchors; ++n) {
      const uint32_t us = ExchangeDurationUs(m, TwrTiming{}, n);
      EXPECT_GE(MaxAnchorsForSlot(m, TwrTiming{}, us), n) << int(m) << " n " << n;
      // One microsecond less than a round with one more anchor does not fit that round.
      EXPECT_EQ(MaxAnchorsForSlot(m, TwrTiming{}, ExchangeDurationUs(m, TwrTiming{}, n + 1) - 1), n)
          << int(m) << " n " << n;
    }
  }
}

}  // namespace
}  // namespace uwb
