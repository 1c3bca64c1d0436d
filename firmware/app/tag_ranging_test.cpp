// TagRanging against a scripted fake radio: the test plays the anchors with exact clock models
// (each anchor's clock = base + t * (1 + ppm), the tag's clock is the reference) and delivers the
// radio events in time order, so every method's full exchange and every fault is deterministic.
#include "firmware/app/tag_ranging.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/common/scalar.h"
#include "core/ranging/twr.h"
#include "core/time/device_time.h"
#include "firmware/app/fake_radio_testutil.h"

namespace uwb {
namespace {

using testing::FakeRadio;
using Ticks = long double;  // unwrapped device ticks

constexpr uint16_t kTag = 0x0101;
constexpr uint16_t kPan = 0xDECA;
constexpr uint16_t kAntd = 16385;
const Ticks kFrameTail = UsToDeviceTicks(60);  // RMARKER -> end of frame (event time)

struct ModelAnchor {
  uint16_t id = 0;
  double distance_m = 5;
  double ppm = 0;
  Ticks base = 0;  // anchor clock at tag time 0
  // faults
  bool drop_responses = false;      // responses never reach the tag
  bool miss_finals = false;         // the anchor never hears the tag's final
  bool truncate_response = false;   // the response arrives one byte short (strict decode fails)
  bool wrong_dst = false;           // responses addressed to another tag
  bool rx_failed = false;           // the tag's radio reports kReceiveFailed instead
  double extra_reply_us = 0;        // late responses
  // state
  bool have_final = false;
  uint8_t final_round = 0;
  uint64_t final_rx_u = 0;
  uint8_t round = 0;
  uint64_t poll_rx_u = 0;

  Ticks tof() const { return MetresToDeviceTicks(distance_m); }
  double e() const { return ppm * 1e-6; }
  uint64_t ClockAt(Ticks t) const { return static_cast<uint64_t>(std::floor(base + t * (1 + e()))); }
  Ticks TagTimeOf(uint64_t anchor_ticks) const { return (Ticks(anchor_ticks) - base) / (1 + e()); }
};

struct Event {
  Ticks t = 0;
  bool sent = false;  // kPacketSent of the tag's frame, else a reception
  bool failed = false;
  std::vector<uint8_t> bytes;
  uint64_t rx_ts = 0;
  hal::RxDiagnostics diag;
};

class Site {
 public:
  Site() {
    // Start near the 40-bit wrap of the tag clock so exchanges straddle it.
    t_ = Ticks(kDeviceTimeWrap) - UsToDeviceTicks(1500);
    radio_.tx_antd = kAntd;
  }
  std::vector<ModelAnchor> anchors;
  FakeRadio& radio() { return radio_; }
  TagRanging& tag() { return tag_; }

  void Configure(RangingMethod method) {
    TagRanging::Settings s;
    s.address = kTag;
    s.pan = kPan;
    s.tx_antenna_delay_ticks = kAntd;
    s.method = method;
    s.anchor_count = static_cast<uint8_t>(anchors.size());
    for (size_t i = 0; i < anchors.size(); ++i) s.anchors[i] = anchors[i].id;
    ASSERT_TRUE(tag_.Configure(s).ok());
  }

  // Runs one round to its end; returns the number of events handled (bounded: never hangs).
  int RunRound() {
    SetNow(t_);
    uint32_t timeout = tag_.StartRound();
    int steps = 0;
    while (tag_.busy() && steps < 200) {
      ++steps;
      HandleNewTx();
      const Ticks deadline =
          timeout == kNoTimeout ? 1e30L : t_ + Ticks(UsToDeviceTicks(double(timeout)));
      auto next = std::min_element(events_.begin(), events_.end(),
                                   [](const Event& a, const Event& b) { return a.t < b.t; });
      if (next == events_.end() || deadline < next->t) {
        if (timeout == kNoTimeout) break;
        SetNow(deadline);
        timeout = tag_.OnEvent(hal::RadioEvent::kTimeout);
        continue;
      }
      Event ev = *next;
      events_.erase(next);
      SetNow(ev.t);
      if (ev.sent) {
        radio_.listening = last_tx_.request.rx_after_tx;
        timeout = tag_.OnEvent(hal::RadioEvent::kPacketSent);
      } else if (radio_.listening) {
        radio_.listening = false;
        if (ev.failed) {
          timeout = tag_.OnEvent(hal::RadioEvent::kReceiveFailed);
        } else {
          radio_.SetRxFrame(ev.bytes, ev.rx_ts, ev.diag);
          timeout = tag_.OnEvent(hal::RadioEvent::kPacketReceived);
        }
      }
    }
    events_.clear();
    t_ += UsToDeviceTicks(10000);  // next round 10 ms later
    return steps;
  }

 private:
  void SetNow(Ticks t) {
    t_ = t;
    radio_.now_ticks = WrapDeviceTime(static_cast<uint64_t>(std::floor(t)));
  }
  Ticks Unwrap(uint64_t ts) const {
    return t_ + Ticks(DeviceTimeDiff(ts, WrapDeviceTime(static_cast<uint64_t>(std::floor(t_)))));
  }
  ModelAnchor* Find(uint16_t id) {
    for (auto& a : anchors) {
      if (a.id == id) return &a;
    }
    return nullptr;
  }

  void HandleNewTx() {
    if (radio_.sent.size() == handled_) return;
    handled_ = radio_.sent.size();
    last_tx_ = radio_.sent.back();
    const Ticks tx_u = Unwrap(last_tx_.timestamp);
    events_.push_back(Event{tx_u + kFrameTail, true, false, {}, 0, {}});
    TwrFrame f;
    ASSERT_TRUE(DecodeTwrFrame(last_tx_.bytes, &f).ok());
    if (f.function == TwrFunction::kPoll) {
      const bool o2m = (f.poll.flags & kPollFlagOneToMany) != 0;
      const size_t n = o2m ? f.poll.count : 1;
      for (size_t i = 0; i < n; ++i) {
        ModelAnchor* a = Find(o2m ? f.poll.anchors[i] : f.mac.dst);
        if (a == nullptr) continue;
        a->round = f.poll.round;
        a->poll_rx_u = a->ClockAt(tx_u + a->tof());
        const double delay_us = f.poll.first_reply_us + double(i) * f.poll.slot_spacing_us +
                                a->extra_reply_us;
        const uint64_t req_u = a->poll_rx_u + uint64_t(UsToDeviceTicks(delay_us));
        const uint64_t actual_u = (req_u & ~uint64_t{511}) + kAntd;
        ResponsePayload r;
        r.round = f.poll.round;
        r.poll_rx_by_anchor = WrapDeviceTime(a->poll_rx_u);
        r.response_tx_by_anchor = WrapDeviceTime(actual_u);
        if (o2m && a->have_final) {
          r.prev_round = a->final_round;
          r.prev_final_valid = true;
          r.prev_final_rx_by_anchor = WrapDeviceTime(a->final_rx_u);
        }
        if (o2m) a->have_final = false;
        std::array<uint8_t, 128> buf{};
        const MacHeader mac{0, kPan, a->wrong_dst ? uint16_t(kTag + 1) : kTag, a->id};
        const size_t len = EncodeResponse(mac, r, buf).value();
        if (a->drop_responses) continue;
        Event ev;
        const Ticks arrive = a->TagTimeOf(actual_u) + a->tof();
        ev.t = arrive + kFrameTail;
        ev.failed = a->rx_failed;
        ev.bytes.assign(buf.begin(), buf.begin() + long(len) - (a->truncate_response ? 1 : 0));
        ev.rx_ts = WrapDeviceTime(static_cast<uint64_t>(std::floor(arrive)));
        ev.diag.rx_dbm = -80;
        ev.diag.fp_dbm = -82;
        // hal sign: positive when the sender (anchor) runs faster than the tag.
        ev.diag.clock_offset_ppm = float(ExactClockOffsetRatio(a->e(), 0) * 1e6);
        events_.push_back(std::move(ev));
      }
    } else if (f.function == TwrFunction::kFinal) {
      for (auto& a : anchors) {
        if (f.mac.dst != kBroadcastAddress && f.mac.dst != a.id) continue;
        if (a.miss_finals || a.round != f.final_msg.round) continue;
        const uint64_t frx_u = a.ClockAt(tx_u + a.tof());
        if ((f.final_msg.flags & kFinalFlagWantReport) != 0) {
          std::array<uint8_t, 128> buf{};
          const MacHeader mac{0, kPan, kTag, a.id};
          const size_t len =
              EncodeReport(mac, ReportPayload{f.final_msg.round, WrapDeviceTime(frx_u)}, buf).value();
          Event ev;
          const Ticks arrive = a.TagTimeOf(frx_u + uint64_t(UsToDeviceTicks(300))) + a.tof();
          ev.t = arrive + kFrameTail;
          ev.bytes.assign(buf.begin(), buf.begin() + long(len));
          ev.rx_ts = WrapDeviceTime(static_cast<uint64_t>(std::floor(arrive)));
          if (!a.drop_responses) events_.push_back(std::move(ev));
        } else {
          a.have_final = true;
          a.final_round = f.final_msg.round;
          a.final_rx_u = frx_u;
        }
      }
    }
  }

  FakeRadio radio_;
  TagRanging tag_{&radio_};
  Ticks t_ = 0;
  size_t handled_ = 0;
  FakeRadio::TxRecord last_tx_;
  std::vector<Event> events_;
};

void AddFiveAnchors(Site& s) {
  const double ppm[5] = {20, -20, 7.5, -13, 0.5};
  const double dist[5] = {3.2, 6.7, 9.1, 4.4, 12.3};
  for (int i = 0; i < 5; ++i) {
    ModelAnchor a;
    a.id = uint16_t(2 + i);
    a.ppm = ppm[i];
    a.distance_m = dist[i];
    a.base = Ticks(1e11) * (i + 1);
    s.anchors.push_back(a);
  }
}

const RangeSample& SampleOf(const RoundResult& r, uint16_t id) {
  for (size_t i = 0; i < r.count; ++i) {
    if (r.samples[i].anchor == id) return r.samples[i];
  }
  static RangeSample none;
  ADD_FAILURE() << "no sample for anchor " << id;
  return none;
}

constexpr double kTickTolM = 2 * kMetresPerDeviceTick;  // timestamp flooring, ~9 mm

TEST(TagRangingOneToMany, FullExchangeUsesNPlusTwoFramesAndRangesExactly) {
  Site s;
  AddFiveAnchors(s);
  s.Configure(RangingMethod::kOneToManyDsTwr);
  s.RunRound();
  EXPECT_FALSE(s.tag().result().has_ranges);  // first round: its timestamps come next round
  EXPECT_EQ(s.radio().sent.size(), 2u);       // poll + final
  EXPECT_EQ(s.tag().result().frames_received, 5u);
  for (int round = 0; round < 3; ++round) {
    s.RunRound();
    const RoundResult& r = s.tag().result();
    ASSERT_TRUE(r.has_ranges);
    ASSERT_EQ(r.count, 5u);
    for (const auto& a : s.anchors) {
      const RangeSample& smp = SampleOf(r, a.id);
      EXPECT_EQ(smp.status, SampleStatus::kOk) << a.id;
      EXPECT_NEAR(smp.range_m, a.distance_m, kTickTolM) << "anchor " << a.id << " at " << a.ppm;
      EXPECT_NEAR(smp.tof_ticks, double(a.tof()), 2.0);
    }
  }
  EXPECT_EQ(s.radio().sent.size(), 8u);  // N + 2 on air per round: 2 from the tag
  // The final is a delayed TX whose time was fixed by the poll: last slot + final gap.
  const auto& final_tx = s.radio().sent.back();
  EXPECT_TRUE(final_tx.request.delayed);
}

TEST(TagRangingOneToMany, LostResponseSkipsOnlyThatAnchor) {
  Site s;
  AddFiveAnchors(s);
  s.Configure(RangingMethod::kOneToManyDsTwr);
  s.RunRound();
  s.anchors[1].drop_responses = true;
  s.RunRound();  // anchor 3's response (carrying round 1's final) is lost
  const RoundResult& r = s.tag().result();
  EXPECT_EQ(SampleOf(r, 3).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(r, 2).status, SampleStatus::kOk);
  EXPECT_EQ(SampleOf(r, 6).status, SampleStatus::kOk);
  s.anchors[1].drop_responses = false;
  s.RunRound();  // round 2 had no response from anchor 3: still skipped
  EXPECT_EQ(SampleOf(s.tag().result(), 3).status, SampleStatus::kTimeout);
  s.RunRound();
  EXPECT_EQ(SampleOf(s.tag().result(), 3).status, SampleStatus::kOk);
  EXPECT_NEAR(SampleOf(s.tag().result(), 3).range_m, s.anchors[1].distance_m, kTickTolM);
}

// SetAnchors() between rounds keeps the previous round: the next round completes the ranges of the
// anchors both lists name (and names only those); a new anchor ranges from the round after.
TEST(TagRangingOneToMany, ChangingTheAnchorListCompletesTheRangesOfTheAnchorsKept) {
  Site s;
  AddFiveAnchors(s);
  s.Configure(RangingMethod::kOneToManyDsTwr);
  const std::array<uint16_t, 4> first{2, 3, 4, 5};
  ASSERT_TRUE(s.tag().SetAnchors(first).ok());
  s.RunRound();
  s.RunRound();
  ASSERT_TRUE(s.tag().result().has_ranges);
  ASSERT_EQ(s.tag().result().count, 4u);
  const std::array<uint16_t, 3> next{6, 4, 2};  // 3 and 5 dropped, 6 new, another order
  ASSERT_TRUE(s.tag().SetAnchors(next).ok());
  s.RunRound();
  const RoundResult& r = s.tag().result();
  ASSERT_TRUE(r.has_ranges);
  ASSERT_EQ(r.count, 2u) << "only 2 and 4 were in both rounds";
  EXPECT_EQ(r.samples[0].anchor, 2);  // the previous round's order
  EXPECT_EQ(r.samples[1].anchor, 4);
  for (size_t i = 0; i < r.count; ++i) {
    EXPECT_EQ(r.samples[i].status, SampleStatus::kOk);
    const ModelAnchor& a = s.anchors[size_t(r.samples[i].anchor - 2)];
    EXPECT_NEAR(r.samples[i].range_m, a.distance_m, kTickTolM);
  }
  s.RunRound();
  ASSERT_EQ(s.tag().result().count, 3u);
  EXPECT_EQ(s.tag().result().samples[0].anchor, 6);
  EXPECT_EQ(SampleOf(s.tag().result(), 6).status, SampleStatus::kOk);
  EXPECT_NEAR(SampleOf(s.tag().result(), 6).range_m, s.anchors[4].distance_m, kTickTolM);
  // No anchor in common: that round reports nothing, the next one all.
  const std::array<uint16_t, 2> other{3, 5};
  ASSERT_TRUE(s.tag().SetAnchors(other).ok());
  s.RunRound();
  EXPECT_FALSE(s.tag().result().has_ranges);
  s.RunRound();
  EXPECT_EQ(s.tag().result().count, 2u);
  const std::array<uint16_t, kMaxPollAnchors + 1> too_many{};
  EXPECT_EQ(s.tag().SetAnchors(too_many).code(), StatusCode::kInvalidArgument);
}

TEST(TagRangingOneToMany, AnchorThatMissedTheFinalIsSkipped) {
  Site s;
  AddFiveAnchors(s);
  s.Configure(RangingMethod::kOneToManyDsTwr);
  s.anchors[4].miss_finals = true;
  s.RunRound();
  s.RunRound();
  EXPECT_EQ(SampleOf(s.tag().result(), 6).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(s.tag().result(), 5).status, SampleStatus::kOk);
}

TEST(TagRangingOneToMany, CorruptWrongAddressFailedAndLateFramesAreIgnored) {
  Site s;
  AddFiveAnchors(s);
  s.Configure(RangingMethod::kOneToManyDsTwr);
  s.RunRound();
  s.anchors[0].truncate_response = true;
  s.anchors[1].wrong_dst = true;
  s.anchors[2].rx_failed = true;
  s.anchors[3].extra_reply_us = 3000;  // far outside the window: the tag has stopped listening
  const int steps = s.RunRound();
  EXPECT_LT(steps, 40);
  const RoundResult& r = s.tag().result();
  EXPECT_EQ(SampleOf(r, 2).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(r, 3).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(r, 4).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(r, 5).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(r, 6).status, SampleStatus::kOk);
  EXPECT_NEAR(SampleOf(r, 6).range_m, s.anchors[4].distance_m, kTickTolM);
  EXPECT_GE(s.tag().counters().bad_frames, 1u);
  EXPECT_GE(s.tag().counters().unexpected_frames, 1u);
  EXPECT_GE(s.tag().counters().rx_errors, 1u);
  EXPECT_FALSE(s.tag().busy());
}

TEST(TagRangingOneToMany, NoAnswerAtAllStillEndsTheRound) {
  Site s;
  AddFiveAnchors(s);
  for (auto& a : s.anchors) a.drop_responses = true;
  s.Configure(RangingMethod::kOneToManyDsTwr);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(s.RunRound(), 10);
    EXPECT_FALSE(s.tag().busy());
  }
  EXPECT_GE(s.tag().counters().timeouts, 3u);
}

TEST(TagRangingOneToMany, RefusedPollLosesOneRoundOnly) {
  Site s;
  AddFiveAnchors(s);
  s.Configure(RangingMethod::kOneToManyDsTwr);
  s.RunRound();
  s.RunRound();
  ASSERT_EQ(SampleOf(s.tag().result(), 2).status, SampleStatus::kOk);
  s.radio().refuse_next_tx = true;  // the radio refuses the poll: the round ends at once
  EXPECT_LT(s.RunRound(), 2);
  EXPECT_FALSE(s.tag().busy());
  EXPECT_EQ(SampleOf(s.tag().result(), 2).status, SampleStatus::kTimeout);
  s.RunRound();  // the previous round is invalid: nothing to complete
  EXPECT_FALSE(s.tag().result().has_ranges);
  s.RunRound();
  EXPECT_EQ(SampleOf(s.tag().result(), 2).status, SampleStatus::kOk);
}

TEST(TagRangingSsTwr, ClockOffsetCorrectionRemovesDrift) {
  Site s;
  AddFiveAnchors(s);
  s.Configure(RangingMethod::kSsTwr);
  s.RunRound();
  const RoundResult& r = s.tag().result();
  ASSERT_TRUE(r.has_ranges);
  EXPECT_EQ(s.radio().sent.size(), 5u);  // one poll per anchor
  for (const auto& a : s.anchors) {
    const RangeSample& smp = SampleOf(r, a.id);
    ASSERT_EQ(smp.status, SampleStatus::kOk);
    // Residual: tof * eA (0 here) + Db * (diag float rounding) + flooring.
    EXPECT_NEAR(smp.range_m, a.distance_m, 0.02) << a.ppm;
    // Without correction the error would be Db * ppm / 2: 400 us * 20 ppm / 2 = 4 ns = 1.2 m.
    const double uncorrected_err_m = 400e-6 * a.ppm * 1e-6 / 2 * kSpeedOfLight;
    if (std::fabs(a.ppm) > 5) {
      EXPECT_GT(std::fabs(uncorrected_err_m), 0.25);
    }
  }
}

TEST(TagRangingSsTwr, TimeoutMovesOnToTheNextAnchor) {
  Site s;
  AddFiveAnchors(s);
  s.anchors[2].drop_responses = true;
  s.Configure(RangingMethod::kSsTwr);
  s.RunRound();
  EXPECT_EQ(SampleOf(s.tag().result(), 4).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(s.tag().result(), 5).status, SampleStatus::kOk);
  EXPECT_EQ(s.radio().sent.size(), 5u);
}

TEST(TagRangingDsTwr, FourFrameExchangePerAnchor) {
  Site s;
  AddFiveAnchors(s);
  s.Configure(RangingMethod::kDsTwr);
  s.RunRound();
  const RoundResult& r = s.tag().result();
  ASSERT_TRUE(r.has_ranges);
  EXPECT_EQ(s.radio().sent.size(), 10u);  // poll + final per anchor (responses/reports by anchors)
  for (const auto& a : s.anchors) {
    EXPECT_EQ(SampleOf(r, a.id).status, SampleStatus::kOk);
    EXPECT_NEAR(SampleOf(r, a.id).range_m, a.distance_m, kTickTolM) << a.ppm;
  }
}

TEST(TagRangingDsTwr, MissingReportOrResponseSkipsAnchor) {
  Site s;
  AddFiveAnchors(s);
  s.anchors[0].miss_finals = true;  // no report follows
  s.anchors[3].truncate_response = true;
  s.Configure(RangingMethod::kDsTwr);
  s.RunRound();
  const RoundResult& r = s.tag().result();
  EXPECT_EQ(SampleOf(r, 2).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(r, 5).status, SampleStatus::kTimeout);
  EXPECT_EQ(SampleOf(r, 3).status, SampleStatus::kOk);
  EXPECT_FALSE(s.tag().busy());
}

TEST(TagRanging, ConfigureRefusedWhileBusy) {
  FakeRadio radio;
  TagRanging tag(&radio);
  TagRanging::Settings st;
  st.anchor_count = 1;
  st.anchors[0] = 2;
  ASSERT_TRUE(tag.Configure(st).ok());
  EXPECT_NE(tag.StartRound(), kNoTimeout);
  EXPECT_TRUE(tag.busy());
  EXPECT_EQ(tag.Configure(st).code(), StatusCode::kFailedPrecondition);
  tag.Abort();
  EXPECT_FALSE(tag.busy());
  st.anchor_count = kMaxPollAnchors + 1;
  EXPECT_EQ(tag.Configure(st).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace uwb
