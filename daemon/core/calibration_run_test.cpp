// CalibrationRun on hand-made reports (issue 13): what counts as a range, progress, completion,
// an anchor that never reports (named), a run with no range at all (failed, naming the anchors),
// and what an accept may change.
#include "daemon/core/calibration_run.h"
#include "daemon/core/calibration_record.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/ranging/range_bias.h"
#include "core/time/device_time.h"

namespace uwb {
namespace {

constexpr int64_t kS = 1'000'000'000;

std::vector<RunAnchor> Square() {
  std::vector<RunAnchor> a;
  const double xy[4][2] = {{0, 0}, {6, 0}, {6, 5}, {0, 5}};
  for (int i = 0; i < 4; ++i) {
    RunAnchor r;
    r.anchor_id = "A" + std::to_string(i);
    r.device_id = 0x100 + uint64_t(i);
    r.short_address = uint16_t(2 + i);
    r.position_m = Eigen::Vector3d(xy[i][0], xy[i][1], 2.0 + 0.3 * i);
    a.push_back(r);
  }
  return a;
}

// The report anchor `from` sends for one slot: exact ranges to every other anchor, plus `extra`.
v1::AnchorRangeReport Report(const std::vector<RunAnchor>& a, size_t from, uint32_t run, uint32_t round) {
  v1::AnchorRangeReport r;
  r.set_run_id(run);
  r.set_round(round);
  for (size_t j = 0; j < a.size(); ++j) {
    if (j == from) continue;
    v1::RangeMeasurement* m = r.add_measurements();
    m->set_anchor_id(a[j].short_address);
    m->set_range_m(float((a[j].position_m - a[from].position_m).norm()));
    m->set_rx_dbm(-80);
    m->set_status(v1::RANGE_STATUS_OK);
  }
  return r;
}

CalibrationPlanInfo Plan(uint32_t slots) {
  CalibrationPlanInfo p;
  p.slots_per_initiator = slots;
  p.ranging_s = 0.1 * slots;
  return p;
}

TEST(CalibrationRun, CollectsCountsAndSolvesExactRangesToMinusThePowerBias) {
  const auto anchors = Square();
  CalibrationRun run(7, CalibrationOptions{}, anchors, 0);
  run.Pushed(12, Plan(3), 1 * kS);
  EXPECT_EQ(run.state(), CalibrationState::kPushing);
  // Another run's report and bad measurements are counted, not used.
  run.OnReport(0x100, Report(anchors, 0, 6, 1), 1 * kS);
  EXPECT_EQ(run.Progress(1 * kS).samples, 0u);
  EXPECT_EQ(run.Progress(1 * kS).ignored_measurements, 3u);
  v1::AnchorRangeReport bad = Report(anchors, 0, 7, 1);
  bad.mutable_measurements(0)->set_range_m(NAN);
  bad.mutable_measurements(1)->set_status(v1::RANGE_STATUS_TIMEOUT);
  bad.mutable_measurements(2)->set_anchor_id(999);  // not in the run
  run.OnReport(0x100, bad, 1 * kS);
  EXPECT_EQ(run.state(), CalibrationState::kCollecting);
  EXPECT_EQ(run.Progress(1 * kS).samples, 0u);
  EXPECT_EQ(run.Progress(1 * kS).ignored_measurements, 6u);
  for (uint32_t round = 1; round <= 3; ++round) {
    EXPECT_FALSE(run.RangingDone());
    for (size_t i = 0; i < anchors.size(); ++i) run.OnReport(anchors[i].device_id, Report(anchors, i, 7, round), 2 * kS);
  }
  EXPECT_TRUE(run.RangingDone());
  const CalibrationProgress p = run.Progress(2 * kS);
  EXPECT_EQ(p.pairs_heard, 6u);
  EXPECT_EQ(p.pairs_expected, 6u);
  EXPECT_EQ(p.slots_done_min, 3u);
  EXPECT_EQ(p.samples, 36u);
  run.Solving();
  run.Solve();
  ASSERT_EQ(run.state(), CalibrationState::kDone) << run.result().progress.message;
  for (const CalibrationAnchorResult& a : run.result().anchors) {
    EXPECT_TRUE(a.delay_estimated) << a.current.anchor_id;
    // -80 dBm carries a power bias the solver removes; the ranges here have none, so every board's
    // combined error comes out as minus that bias: r = |p_i - p_j| + (d_i + d_j) / 2 x 4.69 mm + b.
    EXPECT_NEAR(a.delay_error_ticks, -PowerRangeBiasM(-80) / kMetresPerDeviceTick, 0.2) << a.current.anchor_id;
    EXPECT_TRUE(a.acceptable) << a.flag_names << " " << a.note;
  }
}

TEST(CalibrationRun, AnAnchorThatNeverReportsIsNamedAndNoRangeAtAllFailsNamingThem) {
  const auto anchors = Square();
  {
    CalibrationRun run(8, CalibrationOptions{}, anchors, 0);
    run.Pushed(12, Plan(1), 1 * kS);
    EXPECT_FALSE(run.TimedOut(2 * kS));
    EXPECT_TRUE(run.TimedOut(1 * kS + int64_t(15.2 * kS))) << "2 x 0.1 s + 15 s";
    run.Solve();
    ASSERT_EQ(run.state(), CalibrationState::kFailed);
    const std::string m = run.result().progress.message;
    EXPECT_NE(m.find("no inter-anchor range arrived"), std::string::npos) << m;
    for (const RunAnchor& a : anchors) EXPECT_NE(m.find(a.anchor_id), std::string::npos) << m;
    EXPECT_EQ(run.ToAccept({}).status().code(), StatusCode::kFailedPrecondition);
  }
  {
    // A3 never reports (its peers still range to it): the others complete, A3 is named.
    CalibrationRun run(9, CalibrationOptions{}, anchors, 0);
    run.Pushed(12, Plan(2), 1 * kS);
    for (uint32_t round = 1; round <= 2; ++round)
      for (size_t i = 0; i < 3; ++i) run.OnReport(anchors[i].device_id, Report(anchors, i, 9, round), 2 * kS);
    EXPECT_FALSE(run.RangingDone());
    EXPECT_TRUE(run.TimedOut(int64_t(4.5 * kS))) << "planned end + 3 s passed, nothing for 2 s";
    run.Solve();
    ASSERT_EQ(run.state(), CalibrationState::kDone) << run.result().progress.message;
    bool named = false;
    for (const std::string& p : run.result().problems) named |= p == "anchor A3 sent no range report";
    EXPECT_TRUE(named) << ::testing::PrintToString(run.result().problems);
  }
}

TEST(CalibrationRun, AcceptNamesAnchorsNotInTheRunOrNotAcceptable) {
  const auto anchors = Square();
  CalibrationRun run(10, CalibrationOptions{}, anchors, 0);
  run.Pushed(12, Plan(1), 1 * kS);
  for (size_t i = 0; i < anchors.size(); ++i) run.OnReport(anchors[i].device_id, Report(anchors, i, 10, 1), 2 * kS);
  run.Solve();
  ASSERT_EQ(run.state(), CalibrationState::kDone);
  const auto unknown = run.ToAccept({"A1", "nope"});
  EXPECT_EQ(unknown.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(unknown.status().message()).find("anchor nope is not in calibration run 10"), std::string::npos);
  auto all = run.ToAccept({});
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), 4u);
  run.MarkAccepted({"A0", "A1"}, 13);
  EXPECT_EQ(run.ToAccept({})->size(), 2u) << "accepted ones are not offered again";
  EXPECT_EQ(run.result().accepted_revision, 13);
}

// Self-survey with align_to_survey: the site's survey is in another frame (rotated 0.6 rad, moved
// by (20, -4) m) than the run's constraints (origin A0, +x A1, +y A3), and A2's survey is 0.5 m off
// where it hangs. The proposals come out in the survey's frame, A2 with its displacement.
TEST(CalibrationRun, SelfSurveyAlignedToTheSurveyProposesInTheSitesFrameAndFlagsTheMovedAnchor) {
  std::vector<RunAnchor> truth = Square();
  RunAnchor centre = truth[0];
  centre.anchor_id = "A4";
  centre.device_id = 0x104;
  centre.short_address = 6;
  centre.position_m = Eigen::Vector3d(3.2, 2.4, 2.7);
  truth.push_back(centre);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d t(20, -4, 0);
  std::vector<RunAnchor> survey = truth;
  for (RunAnchor& a : survey) a.position_m = r * a.position_m + t;
  const Eigen::Vector3d off = r * Eigen::Vector3d(0.3, -0.4, 0);  // 0.5 m
  survey[2].position_m += off;
  for (bool align : {false, true}) {
    SCOPED_TRACE(align ? "aligned" : "constraints frame");
    CalibrationOptions o;
    o.delays = false;
    o.self_survey = true;
    o.origin = "A0";
    o.plus_x = "A1";
    o.plus_y = "A3";
    o.align_to_survey = align;
    CalibrationRun run(9, o, survey, 0);
    run.Pushed(12, Plan(2), 1 * kS);
    for (uint32_t round = 1; round <= 2; ++round) {
      for (size_t i = 0; i < truth.size(); ++i) {
        v1::AnchorRangeReport rep = Report(truth, i, 9, round);
        // The reports' ranges carry the power bias the solver removes.
        for (auto& m : *rep.mutable_measurements()) m.set_range_m(m.range_m() + float(PowerRangeBiasM(-80)));
        run.OnReport(truth[i].device_id, rep, 2 * kS);
      }
    }
    run.Solving();
    run.Solve();
    ASSERT_EQ(run.state(), CalibrationState::kDone) << run.result().progress.message;
    const auto& res = run.result().anchors;
    ASSERT_EQ(res.size(), 5u);
    if (!align) {
      EXPECT_NEAR(res[0].proposed_position_m.head<2>().norm(), 0.0, 0.01);  // A0 at the origin
      EXPECT_EQ(run.result().frame.rfind("the run's constraints", 0), 0u) << run.result().frame;
      continue;
    }
    EXPECT_EQ(run.result().frame.rfind("the survey's (aligned on 4 anchors", 0), 0u) << run.result().frame;
    for (size_t i = 0; i < res.size(); ++i) {
      SCOPED_TRACE(res[i].current.anchor_id);
      ASSERT_TRUE(res[i].position_estimated);
      const Eigen::Vector3d hangs = r * truth[i].position_m + t;  // where it is, in the site's frame
      EXPECT_LT((res[i].proposed_position_m - hangs).head<2>().norm(), 0.01);
      EXPECT_EQ(res[i].suspected_displacement_m.has_value(), i == 2);
    }
    ASSERT_TRUE(res[2].suspected_displacement_m.has_value());
    EXPECT_NEAR((*res[2].suspected_displacement_m + off).norm(), 0.0, 0.01);
    EXPECT_NE(res[2].note.find("from its survey position"), std::string::npos) << res[2].note;
    EXPECT_TRUE(res[2].acceptable) << res[2].flag_names;  // accepting it moves it to where it hangs
  }
}


// The stored form (calibration_record.h): a done run read back is the same run (what the API
// serves and what an accept needs), accepted anchors included; a run stored while it was going
// reads back failed, saying uwbd restarted; a corrupt record is refused by name.
TEST(CalibrationRecord, DoneRunRoundTripsAndAnUnfinishedOneReadsBackFailed) {
  const auto anchors = Square();
  CalibrationOptions o;
  o.who = "alice";
  o.rounds = 4;
  o.anchors = {"A0", "A2"};
  CalibrationRun run(21, o, anchors, 0);
  run.set_started_wall_ms(1'700'000'000'000);
  run.Pushed(12, Plan(1), 1 * kS);
  const CalibrationRunRecord going = ToRecord(run, 1 * kS, 1'700'000'000'500);
  EXPECT_EQ(going.state, "pushing");
  EXPECT_FALSE(going.finished_at_ms.has_value());
  EXPECT_EQ(going.who, "alice");
  for (size_t i = 0; i < anchors.size(); ++i) run.OnReport(anchors[i].device_id, Report(anchors, i, 21, 1), 2 * kS);
  run.Solve();
  ASSERT_EQ(run.state(), CalibrationState::kDone);
  run.MarkAccepted({"A1"}, 14);
  const CalibrationRunRecord done = ToRecord(run, 2 * kS, 1'700'000'001'000);
  EXPECT_EQ(done.state, "done");
  EXPECT_EQ(done.finished_at_ms, 1'700'000'001'000);
  EXPECT_EQ(done.accepted, (std::vector<std::string>{"A1"}));
  EXPECT_EQ(done.accepted_revision, 14);

  auto back = FromRecord(done);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  const CalibrationRun& b = **back;
  EXPECT_EQ(b.run_id(), 21u);
  EXPECT_EQ(b.state(), CalibrationState::kDone);
  EXPECT_EQ(b.options().who, "alice");
  EXPECT_EQ(b.options().rounds, 4u);
  EXPECT_EQ(b.options().anchors, o.anchors);
  ASSERT_EQ(b.anchors().size(), anchors.size());
  EXPECT_EQ(b.anchors()[2].device_id, anchors[2].device_id);
  EXPECT_EQ(b.anchors()[2].position_m, anchors[2].position_m);
  EXPECT_EQ(b.result().progress.config_revision, 12);
  EXPECT_EQ(b.result().progress.pairs_heard, run.result().progress.pairs_heard);
  EXPECT_EQ(b.result().progress.message, run.result().progress.message);
  EXPECT_EQ(b.result().accepted_revision, 14);
  ASSERT_EQ(b.result().anchors.size(), run.result().anchors.size());
  for (size_t i = 0; i < b.result().anchors.size(); ++i) {
    const CalibrationAnchorResult& x = run.result().anchors[i];
    const CalibrationAnchorResult& y = b.result().anchors[i];
    EXPECT_EQ(y.current.anchor_id, x.current.anchor_id);
    EXPECT_EQ(y.proposed_delay_ticks, x.proposed_delay_ticks);
    EXPECT_DOUBLE_EQ(y.delay_error_ticks, x.delay_error_ticks);
    EXPECT_DOUBLE_EQ(y.delay_sigma_ticks, x.delay_sigma_ticks);
    EXPECT_EQ(y.acceptable, x.acceptable);
    EXPECT_EQ(y.accepted, x.accepted);
    EXPECT_EQ(y.flag_names, x.flag_names);
  }
  // What an accept after a restart offers: the acceptable ones not accepted yet.
  auto offer = b.ToAccept({});
  ASSERT_TRUE(offer.ok());
  EXPECT_EQ(offer->size(), 3u);

  auto restarted = FromRecord(going);
  ASSERT_TRUE(restarted.ok());
  EXPECT_EQ((*restarted)->state(), CalibrationState::kFailed);
  EXPECT_EQ((*restarted)->result().progress.message, kRestartedDuringRunMessage);
  EXPECT_EQ((*restarted)->ToAccept({}).status().code(), StatusCode::kFailedPrecondition);

  CalibrationRunRecord bad = done;
  bad.result_json = R"({"anchors": []})";
  auto refused = FromRecord(bad);
  EXPECT_EQ(refused.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(std::string(refused.status().message()).find("stored calibration run 21"), std::string::npos);
}

}  // namespace
}  // namespace uwb
