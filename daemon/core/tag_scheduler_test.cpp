// TagScheduler on its own, time moved by hand: what it sends a tag, when, and what an ack, a STALE,
// a still flag, a revision or a forgotten tag change.
#include "daemon/core/tag_scheduler.h"

#include "daemon/configpush/calibration_plan.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <set>
#include <vector>

namespace uwb {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr uint64_t kTag = 0x77;
constexpr uint32_t kRevision = 5;

// A 30 m x 10 m room, 8 anchors at 3 m along both long walls.
std::vector<v1::AnchorConfig> Anchors() {
  std::vector<v1::AnchorConfig> out;
  for (int i = 0; i < 8; ++i) {
    v1::AnchorConfig a;
    a.set_id(uint32_t(10 + i));
    a.set_x_m(float(2 + (i / 2) * 8.5));
    a.set_y_m(i % 2 == 0 ? 0.3f : 9.7f);
    a.set_z_m(3.0f);
    out.push_back(a);
  }
  return out;
}

SchedulerFrame Frame() {
  SchedulerFrame f;
  f.superframe_period_us = 100000;
  f.slot_length_us = 4000;
  f.slot_count = 25;
  f.reserved_slots = 2;
  f.max_anchors = 4;
  f.moving_hz = 10;
  f.still_hz = 1;
  f.floor_hz = 1;
  f.discovery_offsets = 0;  // a shared discovery slot, as with more than 100 tags: tags without a set are probed
  return f;
}

PositionEstimate At(double x, double y) {
  PositionEstimate e;
  e.valid = true;
  e.position_m = Vector3(Scalar(x), Scalar(y), Scalar(1.0));
  e.covariance_m2 = Matrix3::Identity() * Scalar(0.01);
  return e;
}

class TagSchedulerTest : public ::testing::Test {
 protected:
  TagSchedulerTest()
      : scheduler_(TagSchedulerOptions{},
                   [this](uint64_t tag, const v1::TagSchedule& s) { sent_.push_back({tag, s}); },
                   [this](uint64_t tag, double hz) { rates_.push_back({tag, hz}); }) {
    scheduler_.Configure(kRevision, Anchors(), SiteRf(), Frame(), /*two_d=*/true, now_);
  }
  // The tag runs the revision (it gets a probe schedule: checked in its own test, forgotten here)
  // and the server then places it at (x, y).
  void Place(double x, double y) {
    sent_.clear();
    rates_.clear();
    scheduler_.OnConfigApplied(kTag, kRevision, now_);
    ASSERT_EQ(sent_.size(), 1u) << "a probe schedule";
    sent_.clear();
    rates_.clear();
    scheduler_.OnServerEstimate(kTag, At(x, y), now_);
  }
  void Advance(int64_t ns) {
    now_.mono_ns += ns;
    now_.wall_ns += ns;
  }
  v1::TagScheduleAck Ack(uint32_t sequence, v1::ConfigResult result) {
    v1::TagScheduleAck a;
    a.set_sequence(sequence);
    a.set_result(result);
    return a;
  }

  Now now_{10'000'000'000, 1'780'000'000'000'000'000};
  struct Sent {
    uint64_t tag;
    v1::TagSchedule schedule;
  };
  std::vector<Sent> sent_;
  std::vector<std::pair<uint64_t, double>> rates_;
  TagScheduler scheduler_;
};

TEST_F(TagSchedulerTest, APlacedTagGetsItsSetSlotAndRateForTheCurrentRevision) {
  Place(3, 5);
  ASSERT_EQ(sent_.size(), 1u);
  const v1::TagSchedule& s = sent_[0].schedule;
  EXPECT_EQ(sent_[0].tag, kTag);
  EXPECT_EQ(s.config_revision(), kRevision);
  EXPECT_GT(s.sequence(), 0u);
  ASSERT_GE(s.anchors_size(), 3);
  ASSERT_LE(s.anchors_size(), 4);
  // The nearest anchors of the west end, not the far ones.
  for (const v1::AnchorConfig& a : s.anchors()) EXPECT_LT(a.x_m(), 20.0f) << a.id();
  EXPECT_GE(s.schedule().slot_index(), Frame().reserved_slots) << "the discovery slots are reserved";
  EXPECT_LT(s.schedule().slot_index(), Frame().slot_count);
  EXPECT_EQ(s.schedule().slot_length_us(), Frame().slot_length_us);
  EXPECT_EQ(s.schedule().frame_divider(), 1u) << "10 Hz moving";
  ASSERT_EQ(rates_.size(), 1u);
  EXPECT_DOUBLE_EQ(rates_[0].second, 10.0);
  const TagScheduler::TagView* v = scheduler_.tag(kTag);
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(v->sequence, s.sequence());
  EXPECT_EQ(v->acked_sequence, 0u);
}

TEST_F(TagSchedulerTest, RetransmitsUntilAppliedAndRecordsTheLatency) {
  Place(3, 5);
  ASSERT_EQ(sent_.size(), 1u);
  const uint32_t seq = sent_[0].schedule.sequence();
  Advance(100 * kMs);
  scheduler_.Tick(now_);
  EXPECT_EQ(sent_.size(), 1u) << "not before the first retry (200 ms)";
  Advance(200 * kMs);
  scheduler_.Tick(now_);
  ASSERT_EQ(sent_.size(), 2u);
  EXPECT_EQ(sent_[1].schedule.sequence(), seq) << "a retransmission repeats the sequence";
  EXPECT_EQ(scheduler_.counters().retransmissions, 1u);
  Advance(20 * kMs);
  scheduler_.OnAck(kTag, Ack(seq, v1::CONFIG_RESULT_APPLIED), now_);
  EXPECT_EQ(scheduler_.tag(kTag)->acked_sequence, seq);
  ASSERT_EQ(scheduler_.ack_latencies_ns().size(), 1u);
  EXPECT_EQ(scheduler_.ack_latencies_ns()[0], 320 * kMs);
  for (int i = 0; i < 20; ++i) {
    Advance(500 * kMs);
    scheduler_.Tick(now_);
  }
  // Nothing more for an acked schedule while the tag stays put (re-plans keep its cell).
  EXPECT_EQ(sent_.size(), 2u);
}

TEST_F(TagSchedulerTest, NothingIsSentBeforeTheTagRunsTheRevision) {
  scheduler_.OnConfigApplied(kTag, kRevision - 1, now_);
  scheduler_.OnServerEstimate(kTag, At(3, 5), now_);
  Advance(1000 * kMs);
  scheduler_.Tick(now_);
  EXPECT_TRUE(sent_.empty()) << "the tag would answer STALE";
  scheduler_.OnConfigApplied(kTag, kRevision, now_);
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_EQ(sent_[0].schedule.config_revision(), kRevision);
}

TEST_F(TagSchedulerTest, StaleGetsANewSequenceAndAnOlderAckIsIgnored) {
  Place(3, 5);
  const uint32_t seq = sent_.at(0).schedule.sequence();
  scheduler_.OnAck(kTag, Ack(seq - 1, v1::CONFIG_RESULT_APPLIED), now_);
  EXPECT_EQ(scheduler_.tag(kTag)->acked_sequence, 0u) << "an ack of another sequence";
  scheduler_.OnAck(kTag, Ack(seq, v1::CONFIG_RESULT_STALE), now_);
  EXPECT_EQ(scheduler_.counters().stale, 1u);
  Advance(300 * kMs);
  scheduler_.Tick(now_);
  ASSERT_EQ(sent_.size(), 2u);
  EXPECT_GT(sent_[1].schedule.sequence(), seq);
}

TEST_F(TagSchedulerTest, StillTagAsksItsStillRateAndMovingAgainItsMovingRate) {
  Place(3, 5);
  scheduler_.OnAck(kTag, Ack(sent_.at(0).schedule.sequence(), v1::CONFIG_RESULT_APPLIED), now_);
  Advance(100 * kMs);
  scheduler_.OnTagFlags(kTag, v1::FILTER_STATUS_STILL, now_);
  ASSERT_EQ(sent_.size(), 2u);
  EXPECT_EQ(sent_[1].schedule.schedule().frame_divider(), 10u) << "1 Hz of a 10 Hz superframe";
  EXPECT_LT(sent_[1].schedule.schedule().frame_offset(), 10u);
  EXPECT_DOUBLE_EQ(rates_.back().second, 1.0);
  EXPECT_TRUE(scheduler_.tag(kTag)->still);
  Advance(100 * kMs);
  scheduler_.OnTagFlags(kTag, 0, now_);
  ASSERT_EQ(sent_.size(), 3u);
  EXPECT_EQ(sent_[2].schedule.schedule().frame_divider(), 1u);
  EXPECT_DOUBLE_EQ(rates_.back().second, 10.0);
}

TEST_F(TagSchedulerTest, ATagTheServerCannotPlaceProbesAtTheStillRateUntilItsNextEstimate) {
  Place(3, 5);
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_EQ(sent_[0].schedule.schedule().frame_divider(), 1u);
  scheduler_.OnAck(kTag, Ack(sent_[0].schedule.sequence(), v1::CONFIG_RESULT_APPLIED), now_);
  // Its ranges keep coming (its anchors answer), but the server places it no more: a tag that
  // moved where the anchors see it only through a rack.
  v1::RangeReport report;
  for (uint32_t id : {10u, 11u, 12u, 13u}) {
    v1::RangeMeasurement* m = report.add_measurements();
    m->set_anchor_id(id);
    m->set_status(v1::RANGE_STATUS_OK);
  }
  const TagSchedulerOptions o;
  const int64_t probe_after_ns = o.estimate_timeout_ns + o.unlocated_probe_ns;
  for (int64_t t = 0; t < probe_after_ns - 200 * kMs; t += 100 * kMs) {
    Advance(100 * kMs);
    scheduler_.OnRangeReport(kTag, report, now_);
  }
  EXPECT_DOUBLE_EQ(rates_.back().second, 10.0) << "still probing at the moving rate";
  for (int i = 0; i < 5; ++i) {
    Advance(100 * kMs);
    scheduler_.OnRangeReport(kTag, report, now_);
  }
  EXPECT_DOUBLE_EQ(rates_.back().second, 1.0) << "unplaced for longer than the probe: the still rate";
  EXPECT_EQ(sent_.back().schedule.schedule().frame_divider(), 10u);
  // The next estimate brings the moving rate back at once.
  Advance(300 * kMs);
  scheduler_.OnServerEstimate(kTag, At(3.2, 5), now_);
  EXPECT_DOUBLE_EQ(rates_.back().second, 10.0);
  EXPECT_EQ(sent_.back().schedule.schedule().frame_divider(), 1u);
}

TEST_F(TagSchedulerTest, TheServersOwnEstimatesMakeATagStillAndMovingWithoutItsFlag) {
  Place(3, 5);
  Advance(100 * kMs);
  const TagSchedulerOptions o;
  // 10 Hz estimates jittering by a few cm around one place: still after still_after_ns.
  int64_t waited = 0;
  for (int i = 0; waited < o.still_after_ns - 100 * kMs; ++i, waited += 100 * kMs) {
    scheduler_.OnServerEstimate(kTag, At(3 + 0.03 * (i % 3), 5 - 0.02 * (i % 2)), now_);
    Advance(100 * kMs);
  }
  ASSERT_FALSE(rates_.empty());
  EXPECT_DOUBLE_EQ(rates_.back().second, 10.0) << "not still yet";
  for (int i = 0; i < 3; ++i) {
    scheduler_.OnServerEstimate(kTag, At(3.01, 5), now_);
    Advance(100 * kMs);
  }
  EXPECT_DOUBLE_EQ(rates_.back().second, 1.0) << "held within the radius for still_after_ns";
  EXPECT_TRUE(scheduler_.tag(kTag)->still);
  // One estimate outside the radius: moving at once, whatever the tag's flag said.
  scheduler_.OnTagFlags(kTag, v1::FILTER_STATUS_STILL, now_);
  scheduler_.OnServerEstimate(kTag, At(4.0, 5), now_);
  EXPECT_DOUBLE_EQ(rates_.back().second, 10.0);
  EXPECT_FALSE(scheduler_.tag(kTag)->still);
}

TEST_F(TagSchedulerTest, ATagWithNoSetProbesGroupByGroupInItsOwnSlotUntilAnAnchorAnswers) {
  scheduler_.OnConfigApplied(kTag, kRevision, now_);
  ASSERT_EQ(sent_.size(), 1u);
  const v1::TagSchedule first = sent_[0].schedule;
  EXPECT_EQ(first.anchors_size(), int(Frame().max_anchors)) << "a probe group of max_anchors anchors";
  EXPECT_GE(first.schedule().slot_index(), Frame().reserved_slots) << "its own slot, not the discovery slot";
  EXPECT_EQ(first.schedule().frame_divider(), 10u) << "at the still rate";
  // The group is compact: all its anchors within one end or the other of the 30 m room.
  float lo = 1e9f, hi = -1e9f;
  for (const v1::AnchorConfig& a : first.anchors()) {
    lo = std::min(lo, a.x_m());
    hi = std::max(hi, a.x_m());
  }
  EXPECT_LT(hi - lo, 10.0f);
  // Reports of rounds nobody answered: after probe_dwell_ns the next group.
  v1::RangeReport silent;
  for (const v1::AnchorConfig& a : first.anchors()) {
    v1::RangeMeasurement* m = silent.add_measurements();
    m->set_anchor_id(a.id());
    m->set_status(v1::RANGE_STATUS_TIMEOUT);
  }
  const TagSchedulerOptions o;
  int64_t waited = 0;
  for (; waited + 1000 * kMs < o.probe_dwell_ns; waited += 1000 * kMs) {
    Advance(1000 * kMs);
    scheduler_.OnRangeReport(kTag, silent, now_);
  }
  EXPECT_EQ(sent_.size(), 1u) << "the first group keeps its dwell";
  Advance(o.probe_dwell_ns - waited);
  scheduler_.Tick(now_);
  ASSERT_GE(sent_.size(), 2u);
  const v1::TagSchedule second = sent_.back().schedule;
  std::set<uint32_t> a1, a2;
  for (const v1::AnchorConfig& a : first.anchors()) a1.insert(a.id());
  for (const v1::AnchorConfig& a : second.anchors()) a2.insert(a.id());
  EXPECT_NE(a1, a2) << "another group";
  // One anchor of it answers: the tag gets its discovery set around that anchor.
  v1::RangeReport heard;
  v1::RangeMeasurement* m = heard.add_measurements();
  m->set_anchor_id(*a2.begin());
  m->set_status(v1::RANGE_STATUS_OK);
  Advance(1000 * kMs);
  scheduler_.OnRangeReport(kTag, heard, now_);
  const v1::TagSchedule third = sent_.back().schedule;
  bool has = false;
  for (const v1::AnchorConfig& a : third.anchors()) has = has || a.id() == *a2.begin();
  EXPECT_TRUE(has) << "the answering anchor is in its set";
}

TEST_F(TagSchedulerTest, TheSetFollowsTheTagWithHysteresis) {
  Place(3, 5);
  auto ids = [](const v1::TagSchedule& s) {
    std::set<uint32_t> out;
    for (const auto& a : s.anchors()) out.insert(a.id());
    return out;
  };
  const std::set<uint32_t> west = ids(sent_.at(0).schedule);
  // Walks east at 1 m/s with an estimate every 100 ms.
  for (int i = 1; i <= 240; ++i) {
    Advance(100 * kMs);
    scheduler_.OnServerEstimate(kTag, At(3 + 0.1 * i, 5), now_);
    scheduler_.Tick(now_);
    if (!sent_.empty() && sent_.back().tag == kTag)
      scheduler_.OnAck(kTag, Ack(sent_.back().schedule.sequence(), v1::CONFIG_RESULT_APPLIED), now_);
  }
  const std::set<uint32_t> east = ids(sent_.back().schedule);
  EXPECT_NE(west, east);
  EXPECT_GE(scheduler_.tag(kTag)->set_changes, 1u);
  EXPECT_LE(scheduler_.tag(kTag)->set_changes, 6u) << "no flapping on a 24 m walk past 4 anchor pairs";
  // Standing on one spot, jittering by 5 cm: no change at all.
  const uint32_t changes = scheduler_.tag(kTag)->set_changes;
  for (int i = 0; i < 100; ++i) {
    Advance(100 * kMs);
    scheduler_.OnServerEstimate(kTag, At(27 + (i % 2 == 0 ? 0.05 : -0.05), 5), now_);
  }
  EXPECT_EQ(scheduler_.tag(kTag)->set_changes, changes);
}

TEST_F(TagSchedulerTest, ForgetDropsTheTagAndANewRevisionChoosesAgain) {
  Place(3, 5);
  ASSERT_NE(scheduler_.tag(kTag), nullptr);
  scheduler_.Forget(kTag);
  EXPECT_EQ(scheduler_.tag(kTag), nullptr);
  EXPECT_TRUE(scheduler_.plan().tags.empty());

  Place(3, 5);
  sent_.clear();
  scheduler_.Configure(kRevision + 1, Anchors(), SiteRf(), Frame(), true, now_);
  EXPECT_TRUE(scheduler_.tag(kTag)->anchors.empty()) << "a set of the old survey is not kept";
  Advance(300 * kMs);
  scheduler_.OnServerEstimate(kTag, At(3, 5), now_);
  EXPECT_TRUE(sent_.empty()) << "still on the old revision";
  scheduler_.OnConfigApplied(kTag, kRevision + 1, now_);
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_EQ(sent_[0].schedule.config_revision(), kRevision + 1);
}

// Issue 13 under per-tag scheduling: the calibration revision's frame (AddCalibrationPlan) keeps
// every tag slot out of the calibration window while the run lasts, and the revision after it gives
// the time back. Spatial reuse off: every tag needs a cell of its own, so a full channel uses every
// slot the planner may. Two sites: 5 anchors and 20 tags (the window cuts the superframe's end),
// 8 anchors and 60 tags (the superframe is stretched: cutting would leave 2 slots).
struct CalibrationCase {
  size_t anchors;
  int tags;
  bool stretched;
};
class TagSchedulerCalibration : public ::testing::TestWithParam<CalibrationCase> {};

TEST_P(TagSchedulerCalibration, NoTagSlotOverlapsTheCalibrationWindowAndTheTimeComesBack) {
  const CalibrationCase c = GetParam();
  SiteSettings site;
  site.rate_hz = 10;
  site.scheduling.per_tag = true;
  site.scheduling.max_anchors = 4;
  std::vector<ConfigAnchor> table;
  for (const v1::AnchorConfig& a : Anchors()) table.push_back(ConfigAnchor{uint16_t(a.id()), a.x_m(), a.y_m(), a.z_m(), 16385, 0});
  table.resize(c.anchors);
  SchedulerFrame normal;
  const v1::ConfigPush normal_push = BuildSiteConfig(site, table, uint32_t(c.tags), SiteBounds{}, nullptr, &normal);
  v1::ConfigPush push = normal_push;
  SchedulerFrame frame = normal;
  CalibrationPlanRequest request;
  request.tags = uint32_t(c.tags);
  auto info = AddCalibrationPlan(request, &push, &frame);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->superframe_period_us > normal.superframe_period_us, c.stretched);
  const uint32_t cal_start = push.calibration().first_slot_start_us();
  const uint32_t cal_end = cal_start + info->initiators * info->slot_length_us;
  ASSERT_LE(cal_end, push.schedule().superframe_period_us());

  std::map<uint64_t, v1::TagSchedule> last;
  TagSchedulerOptions options;
  options.spatial_reuse = false;
  TagScheduler scheduler(options, [&](uint64_t tag, const v1::TagSchedule& s) { last[tag] = s; });
  Now now{10'000'000'000, 1'780'000'000'000'000'000};
  // Tags spread over the room, placed by the server: every one asks 10 Hz (moving).
  auto run_revision = [&](uint32_t revision, const v1::ConfigPush& p, const SchedulerFrame& f) {
    last.clear();
    scheduler.Configure(revision, std::vector<v1::AnchorConfig>(p.anchors().begin(), p.anchors().end()), SiteRf(), f,
                        true, now);
    for (int i = 0; i < c.tags; ++i) {
      scheduler.OnConfigApplied(100 + uint64_t(i), revision, now);
      scheduler.OnServerEstimate(100 + uint64_t(i), At(0.5 + 0.3 * i, 2.0 + (i % 7)), now);
    }
    now.mono_ns += 11'000'000'000;  // past replan_interval_ns: one whole-site Plan()
    now.wall_ns += 11'000'000'000;
    scheduler.Tick(now);
    double hz = 0;
    for (const auto& [tag, s] : last) hz += 1e6 / (double(s.schedule().frame_divider()) * s.schedule().superframe_period_us());
    return hz;
  };
  const double during_hz = run_revision(kRevision, push, frame);
  ASSERT_EQ(last.size(), size_t(c.tags)) << "every tag keeps a schedule during the run";
  EXPECT_EQ(scheduler.plan().slot_count, info->tag_slots);
  uint32_t latest_end = 0;
  for (const auto& [tag, s] : last) {
    const v1::RangingSchedule& r = s.schedule();
    EXPECT_EQ(r.superframe_period_us(), push.schedule().superframe_period_us()) << "the ConfigPush's superframe";
    const uint32_t start = r.slot_index() * r.slot_length_us(), end = start + r.slot_length_us();
    EXPECT_TRUE(end <= cal_start || start >= cal_end)
        << "tag " << tag << " slot " << r.slot_index() << " [" << start << ", " << end << ") us overlaps the calibration slots ["
        << cal_start << ", " << cal_end << ")";
    latest_end = std::max(latest_end, end);
  }
  EXPECT_EQ(latest_end, cal_start) << "the planner used the slots up to the window (a full channel)";

  const double after_hz = run_revision(kRevision + 1, normal_push, normal);  // the run ended
  ASSERT_EQ(last.size(), size_t(c.tags));
  EXPECT_EQ(scheduler.plan().slot_count, info->tag_slots_normal) << "every slot back";
  EXPECT_EQ(last.begin()->second.schedule().superframe_period_us(), normal.superframe_period_us);
  EXPECT_GT(after_hz, during_hz);
  std::printf("calibration under per-tag scheduling, %zu anchors: %d tags got %.1f Hz in all during the run (%u of %u "
              "tag slots, superframe %u us), %.1f Hz after it\n",
              c.anchors, c.tags, during_hz, info->tag_slots, info->tag_slots_normal, info->superframe_period_us, after_hz);
}

INSTANTIATE_TEST_SUITE_P(Sites, TagSchedulerCalibration,
                         ::testing::Values(CalibrationCase{5, 40, false}, CalibrationCase{8, 60, true}));

}  // namespace
}  // namespace uwb
