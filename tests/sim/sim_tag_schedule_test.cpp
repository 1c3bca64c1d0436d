// TagSchedule end to end in the simulator: the firmware tag of firmware/app, on the simulated
// DW3000 medium, takes a per-tag slot, rate and anchor set (Board::OnTagSchedule, the handler the
// gateway session calls) and keeps its track; with the whole table and a short slot it rotates
// through the anchors (discovery) and finds every one it hears.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "firmware/app/tdma.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/sim/sim_test_util.h"

namespace uwb {
namespace {

using testing::ScenarioFromFile;

const std::string kScenarioDir = UWB_SCENARIO_DIR;
constexpr int64_t kMs = 1'000'000;

struct Round {
  int64_t start_ns;
  std::vector<uint16_t> polled;  // every anchor of the round's samples
  std::vector<uint16_t> heard;   // those with an OK range
};

class RoundObserver final : public BoardObserver {
 public:
  void OnRound(uint16_t, const RoundResult& r, const float*, int64_t, int64_t start, int64_t) override {
    Round round{start, {}, {}};
    for (size_t i = 0; r.has_ranges && i < r.count; ++i) {
      round.polled.push_back(r.samples[i].anchor);
      if (r.samples[i].status == SampleStatus::kOk) round.heard.push_back(r.samples[i].anchor);
    }
    rounds.push_back(round);
  }
  void OnTrack(uint16_t, const TrackState& state, const EpochQuality&) override { tracks.push_back(state); }
  std::vector<Round> rounds;
  std::vector<TrackState> tracks;
};

size_t FirstTag(sim::SimSite& site) {
  for (size_t i = 0; i < site.size(); ++i) {
    if (site.platform(i).role == sim::BoardRole::kTag) return i;
  }
  return site.size();
}

sim::Scenario StaticPaperRoom(const Eigen::Vector3d& at) {
  sim::Scenario sc = ScenarioFromFile(kScenarioDir + "/paper-room.toml");
  EXPECT_EQ(sc.tags.size(), 1u);
  sc.tags[0].motion.kind = sim::MotionKind::kStatic;
  sc.tags[0].motion.points = {at};
  return sc;
}

uwb_v1_TagSchedule Schedule(const BoardConfig& running, uint32_t sequence, uint32_t slot_index,
                            uint32_t slot_length_us, uint32_t divider, uint32_t offset,
                            const std::vector<uint32_t>& anchors) {
  uwb_v1_TagSchedule t = uwb_v1_TagSchedule_init_zero;
  t.config_revision = running.revision;
  t.sequence = sequence;
  t.has_schedule = true;
  t.schedule.superframe_period_us = running.schedule.superframe_period_us;
  t.schedule.slot_count = running.schedule.superframe_period_us / slot_length_us;
  t.schedule.slot_index = slot_index;
  t.schedule.slot_length_us = slot_length_us;
  t.schedule.frame_divider = divider;
  t.schedule.frame_offset = offset;
  for (uint32_t id : anchors) t.anchors[t.anchors_count++] = uwb_v1_AnchorConfig{id, 0, 0, 0, 0, 0};
  return t;
}

// Five anchors, a static tag: after 5 s with all of them, a TagSchedule gives it 4 of them (0x06
// dropped, a new poll order), slot 2 of 25 ms and half the rate (divider 2, offset 1). The rounds
// then start only at 50 ms into the odd superframes, range only the 4 (in the new order), every
// round with 4 ranges, and the track goes on without a gap longer than two rounds and within 15 cm.
TEST(SimTagSchedule, ATagTakesItsSlotRateAndAnchorsAndKeepsItsTrack) {
  const Eigen::Vector3d truth(4.0, 4.5, 1.0);
  sim::SiteOptions o;
  o.calibrated_antenna_delays = true;
  sim::SimSite site(StaticPaperRoom(truth), o);
  RoundObserver rec;
  site.SetObserver(&rec);
  ASSERT_TRUE(site.Boot().ok());
  const size_t t = FirstTag(site);
  ASSERT_LT(t, site.size());
  site.world().RunUntil(5 * sim::kPsPerS);
  Board& tag = site.firmware(t);
  const uint32_t period_us = tag.config().schedule.superframe_period_us;
  ASSERT_EQ(period_us, 100000u);
  std::set<uint16_t> before;
  for (const Round& r : rec.rounds) before.insert(r.heard.begin(), r.heard.end());
  EXPECT_EQ(before, (std::set<uint16_t>{2, 3, 4, 5, 6}));
  ASSERT_FALSE(rec.tracks.empty());

  const Status v = tag.OnTagSchedule(Schedule(tag.config(), 1, 2, 25000, 2, 1, {5, 2, 4, 3}));
  ASSERT_TRUE(v.ok()) << v.message();
  const size_t first_round = rec.rounds.size(), first_track = rec.tracks.size();
  const int64_t applied_ns = 5 * 1000 * kMs;
  site.world().RunUntil(15 * sim::kPsPerS);
  site.SetObserver(nullptr);

  size_t rounds = 0;
  for (size_t i = first_round; i < rec.rounds.size(); ++i) {
    const Round& r = rec.rounds[i];
    if (r.start_ns < applied_ns + 100 * kMs) continue;  // the round in flight when it arrived
    ++rounds;
    EXPECT_EQ((r.start_ns / (100 * kMs)) % 2, 1) << r.start_ns;
    EXPECT_EQ(r.start_ns % (100 * kMs), 50 * kMs) << r.start_ns;
    // The first round completes the ranges of the last round before the change (its poll order)
    // for the anchors the new set kept: no round is lost to the change.
    if (rounds == 1) {
      EXPECT_EQ(std::set<uint16_t>(r.polled.begin(), r.polled.end()), (std::set<uint16_t>{2, 3, 4, 5}));
    } else {
      EXPECT_EQ(r.polled, (std::vector<uint16_t>{5, 2, 4, 3})) << r.start_ns;
    }
    EXPECT_EQ(r.heard.size(), 4u) << r.start_ns;
  }
  EXPECT_GE(rounds, 48u) << "5 Hz for ~10 s";
  EXPECT_LE(rounds, 50u);
  int64_t last = applied_ns, gap = 0;
  double worst = 0;
  size_t fixes = 0;
  for (size_t i = first_track; i < rec.tracks.size(); ++i) {
    const TrackState& s = rec.tracks[i];
    gap = std::max(gap, s.t_ns - last);
    last = s.t_ns;
    worst = std::max(worst, (s.position.cast<double>() - truth).norm());
    ++fixes;
  }
  EXPECT_GE(fixes, 45u);
  EXPECT_LE(gap, 400 * kMs) << "track gap after the schedule change";
  EXPECT_LT(worst, 0.15);
  RecordProperty("tag_schedule_worst_error_mm", int(worst * 1000));
}

// Discovery: a TagSchedule with an empty set (the whole table) and a 1.5 ms slot, which fits 3 of
// the 5 anchors per round: the tag rotates through the table, hears all 5 and gets a fix.
TEST(SimTagSchedule, DiscoveryWithAShortSlotFindsEveryAnchorItHears) {
  const Eigen::Vector3d truth(4.0, 4.5, 1.0);
  sim::SiteOptions o;
  o.calibrated_antenna_delays = true;
  sim::SimSite site(StaticPaperRoom(truth), o);
  RoundObserver rec;
  ASSERT_TRUE(site.Boot().ok());
  const size_t t = FirstTag(site);
  ASSERT_LT(t, site.size());
  Board& tag = site.firmware(t);
  ASSERT_EQ(MaxAnchorsForSlot(tag.config().method, TwrTiming{}, 1500), 3u);
  const Status v = tag.OnTagSchedule(Schedule(tag.config(), 1, 0, 1500, 1, 0, {}));
  ASSERT_TRUE(v.ok()) << v.message();
  site.SetObserver(&rec);
  site.world().RunUntil(5 * sim::kPsPerS);
  site.SetObserver(nullptr);
  std::set<uint16_t> heard;
  size_t rounds = 0;
  for (const Round& r : rec.rounds) {
    if (r.polled.empty()) continue;
    ++rounds;
    EXPECT_LE(r.polled.size(), 3u);
    heard.insert(r.heard.begin(), r.heard.end());
  }
  EXPECT_GE(rounds, 40u);
  EXPECT_EQ(heard, (std::set<uint16_t>{2, 3, 4, 5, 6}));
  ASSERT_FALSE(rec.tracks.empty()) << "no fix from the rotating rounds";
  EXPECT_LT((rec.tracks.back().position.cast<double>() - truth).norm(), 0.3);
}

}  // namespace
}  // namespace uwb
