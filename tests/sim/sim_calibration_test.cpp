// Field calibration end to end in lockstep (issue 13): the real firmware boards of paper-room,
// uncalibrated (true antenna delays spread around the nominal the survey holds), and the real
// gateway core (tests/support/gateway_cosim.h). The gateway runs a calibration: the anchors range
// each other by DS-TWR in their calibration slots and send the ranges up, the gateway restores the
// normal schedule and solves; the operator accepts; every board acks the new revision; the anchors'
// delay errors shrink and the tag's positions get better. A second scenario mounts one anchor 0.5 m
// from where the survey says: the run flags it and refuses to accept it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "daemon/calibration/calibration_types.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/sim/sim_test_util.h"
#include "tests/support/gateway_cosim.h"

namespace uwb::testing {
namespace {

std::string TempDir(const std::string& name) {
  const std::string dir = std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// Median horizontal error of the tag's fixes in [from_s, to_s).
double MedianError(const CosimTagTrack& t, double from_s, double to_s) {
  std::vector<double> e;
  for (size_t i = 0; i < t.fix_t_ns.size(); ++i) {
    const double s = double(t.fix_t_ns[i]) * 1e-9;
    if (s >= from_s && s < to_s) e.push_back(t.error_2d_m[i]);
  }
  if (e.empty()) return NAN;
  std::sort(e.begin(), e.end());
  return e[e.size() / 2];
}

// Runs until the calibration run is finished (or `limit_s`); false on the limit.
bool RunUntilFinished(GatewayCosim& sim, double limit_s) {
  while (sim.now_s() < limit_s) {
    sim.RunUntil(sim.now_s() + 0.1);
    if (sim.core().calibration() != nullptr && sim.core().calibration()->finished()) return true;
  }
  return false;
}

bool AllAcked(GatewayCosim& sim) {
  for (const auto& [id, d] : sim.core().registry().devices()) {
    if (d.record.state != DeviceState::kApproved) continue;
    if (d.record.acked_revision.value_or(0) < sim.core().revision()) return false;
  }
  return true;
}

// The combined (TX + RX) delay error of anchor board `b` against `register_ticks`.
double TrueDelayError(sim::SimSite& site, uint64_t device_id, uint16_t register_ticks) {
  for (size_t i = 0; i < site.size(); ++i) {
    if ((sim::kDeviceIdBase | site.platform(i).id()) != device_id) continue;
    const auto& p = site.platform(i).radio.params();
    return p.true_tx_antenna_delay_ticks + p.true_rx_antenna_delay_ticks - 2.0 * register_ticks;
  }
  ADD_FAILURE() << "no board " << device_id;
  return NAN;
}

class SimCalibrationSeeds : public ::testing::TestWithParam<uint64_t> {};

TEST_P(SimCalibrationSeeds, PaperRoomUncalibratedRunAcceptAckAndTheTagImproves) {
  const std::string dir = TempDir("uwb-calib-e2e-" + std::to_string(GetParam()));
  CosimOptions o;
  o.state_dir = dir;
  o.calibrated = false;
  sim::Scenario sc = ScenarioFromFile(std::string(UWB_SCENARIO_DIR) + "/paper-room.toml");
  sc.sim.antenna_delay_spread_ticks = 30;  // the issue's +/-30 ticks
  sc.sim.seed = GetParam();
  // The tag's own delays are nominal (a calibrated tag: tag calibration is not part of this run),
  // so what changes is the anchors' part of every range.
  sc.tags[0].tx_antenna_delay_ticks = 16385;
  sc.tags[0].rx_antenna_delay_ticks = 16385;
  {
    GatewayCosim sim(sc, o);
    ASSERT_TRUE(sim.Start().ok());
    sim.RunUntil(4.0);
    ASSERT_TRUE(AllAcked(sim)) << "boards not enrolled and configured by 4 s";
    sim.RunUntil(14.0);
    const double before2_m = MedianError(sim.tracks()[0], 4.0, 14.0);

    CalibrationOptions co;
    co.rounds = 10;
    bool started = false;
    sim.core().StartCalibration(co, [&](Result<ControlReply> r) {
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      EXPECT_NE(r->calibration_run, 0u);
      started = true;
    });
    const double t0 = sim.now_s();
    ASSERT_TRUE(RunUntilFinished(sim, t0 + 60)) << "calibration run did not finish";
    ASSERT_TRUE(started);
    const double run_s = sim.now_s() - t0;
    // Tags keep ranging during the run: the calibration slots come after the tag's slot.
    size_t fixes_during = 0;
    for (int64_t t : sim.tracks()[0].fix_t_ns) fixes_during += double(t) * 1e-9 >= t0 && double(t) * 1e-9 < t0 + run_s;
    std::printf("calibration: the tag had %zu fixes during the %.2f s run (10 Hz)\n", fixes_during, run_s);
    EXPECT_GE(double(fixes_during), 0.8 * 10 * run_s);
    const CalibrationRun& run = *sim.core().calibration();
    ASSERT_EQ(run.state(), CalibrationState::kDone) << run.result().progress.message;
    const CalibrationResult& res = run.result();
    EXPECT_EQ(res.progress.pairs_heard, 10u);
    EXPECT_EQ(res.progress.pairs_expected, 10u);
    EXPECT_GE(res.progress.slots_done_min, res.progress.slots_per_initiator);
    EXPECT_FALSE(sim.core().publisher().site_config().has_calibration()) << "normal schedule not restored";
    ASSERT_EQ(res.anchors.size(), 5u);
    double before_sq = 0, after_sq = 0;
    for (const CalibrationAnchorResult& a : res.anchors) {
      EXPECT_TRUE(a.delay_estimated) << a.current.anchor_id << ": " << a.note;
      EXPECT_TRUE(a.acceptable) << a.current.anchor_id << ": " << a.flag_names << " " << a.note;
      const double truth = TrueDelayError(sim.site(), a.current.device_id, a.current.antenna_delay_ticks);
      // Inside the stated uncertainty (10 rounds: sigma about 3-4 ticks combined).
      EXPECT_LE(std::abs(a.delay_error_ticks - truth), 3 * std::max(a.delay_sigma_ticks, 1.0))
          << a.current.anchor_id << ": " << a.delay_error_ticks << " +- " << a.delay_sigma_ticks << " vs " << truth;
      before_sq += truth * truth;
      const double left = TrueDelayError(sim.site(), a.current.device_id, a.proposed_delay_ticks);
      after_sq += left * left;
    }
    const double before_rms = std::sqrt(before_sq / 5), after_rms = std::sqrt(after_sq / 5);
    std::printf("calibration: run %.2f s site time (ranging %.2f s), %llu samples; combined delay error rms %.1f -> %.1f ticks\n",
                run_s, res.progress.ranging_s, (unsigned long long)res.progress.samples, before_rms, after_rms);
    RecordProperty("run_site_s", std::to_string(run_s));
    EXPECT_LE(run_s, 20.0) << "a 5-anchor run within 20 s of site time";
    EXPECT_LE(after_rms, 2.0 * 2) << "combined (TX + RX) error: 2 ticks per register";

    // Nothing changed on the boards before the accept: the survey still holds the old delays.
    for (const AnchorRecord& a : sim.core().publisher().survey()) EXPECT_EQ(a.fields.antenna_delay_ticks, 16385);

    bool accepted = false;
    sim.core().AcceptCalibration(run.run_id(), {}, "operator", [&](Result<ControlReply> r) {
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      accepted = true;
    });
    const double ta = sim.now_s();
    while (sim.now_s() < ta + 10 && !(accepted && AllAcked(sim))) sim.RunUntil(sim.now_s() + 0.1);
    ASSERT_TRUE(accepted);
    ASSERT_TRUE(AllAcked(sim)) << "boards did not ack the accepted revision";
    std::printf("calibration: accepted, every board acked revision %lld after %.2f s\n",
                (long long)sim.core().revision(), sim.now_s() - ta);
    for (const CalibrationAnchorResult& a : run.result().anchors) EXPECT_TRUE(a.accepted);
    // The survey history names who and says before/after.
    const AnchorRecord& first = sim.core().publisher().survey().front();
    auto hist = sim.store().AnchorHistory(first.fields.id);
    ASSERT_TRUE(hist.ok());
    ASSERT_FALSE(hist->empty());
    EXPECT_NE(hist->back().who.find("operator (calibration run"), std::string::npos) << hist->back().who;

    const double t_after = sim.now_s() + 1.0;
    sim.RunUntil(t_after + 10.0);
    const double after_m = MedianError(sim.tracks()[0], t_after, t_after + 10.0);
    std::printf("calibration: tag median horizontal error %.3f m before, %.3f m after\n", before2_m, after_m);
    // Measured: seed 2024 0.058 m -> 0.025 m (see the printout for the others). Bound with margin:
    // at least 30 % better, under 4 cm.
    EXPECT_LT(after_m, 0.7 * before2_m) << "the tag's accuracy must improve";
    EXPECT_LT(after_m, 0.04);
  }
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Seeds, SimCalibrationSeeds, ::testing::Values(2024u, 1u, 2u));

// More than 24 anchors (multi-part ConfigPush, docs/protocol.md): the warehouse's 28 anchors (2
// tags kept, for speed), uncalibrated. Every board holds the whole table (the push travelled in 2
// parts, initiators in initiator_bits); the run covers all 28 and its proposals bring the delays
// within 2 ticks per register, within 60 s of site time.
TEST(SimCalibration, WarehouseRunOverAll28AnchorsInTwoPartPushes) {
  const std::string dir = TempDir("uwb-calib-28");
  CosimOptions o;
  o.state_dir = dir;
  o.calibrated = false;
  sim::Scenario sc = ScenarioFromFile(std::string(UWB_SCENARIO_DIR) + "/warehouse.toml");
  ASSERT_EQ(sc.anchors.size(), 28u);
  sc.tags.resize(2);
  sc.sim.antenna_delay_spread_ticks = 30;
  sc.sim.seed = 3;
  {
    GatewayCosim sim(sc, o);
    ASSERT_TRUE(sim.Start().ok());
    sim.RunUntil(5.0);
    ASSERT_TRUE(AllAcked(sim)) << "boards not enrolled and configured by 5 s";
    for (size_t i = 0; i < sim.site().size(); ++i) {
      EXPECT_EQ(sim.site().firmware(i).config().anchor_count, 28u) << "board " << i << ": the whole table";
    }
    sim.core().StartCalibration(CalibrationOptions{}, [&](Result<ControlReply> r) { ASSERT_TRUE(r.ok()) << r.status().ToString(); });
    sim.RunUntil(sim.now_s() + 0.2);
    ASSERT_TRUE(sim.core().publisher().site_config().has_calibration());
    EXPECT_EQ(sim.core().publisher().site_config().calibration().initiator_bits().size(), 4u);
    const double t0 = sim.now_s();
    ASSERT_TRUE(RunUntilFinished(sim, t0 + 90));
    const double run_s = sim.now_s() - t0;
    const CalibrationRun& run = *sim.core().calibration();
    ASSERT_EQ(run.state(), CalibrationState::kDone) << run.result().progress.message;
    const CalibrationResult& res = run.result();
    ASSERT_EQ(res.anchors.size(), 28u);
    double after_sq = 0;
    int n = 0;
    for (const CalibrationAnchorResult& a : res.anchors) {
      if (!a.delay_estimated) continue;
      const double left = TrueDelayError(sim.site(), a.current.device_id, a.proposed_delay_ticks);
      after_sq += left * left;
      ++n;
    }
    const double after_rms = n ? std::sqrt(after_sq / n) : NAN;
    std::printf("calibration 28 anchors: run %.2f s site time, pairs %u/%u, %d estimated, combined delay error rms %.1f ticks\n",
                run_s, res.progress.pairs_heard, res.progress.pairs_expected, n, after_rms);
    EXPECT_EQ(n, 28) << "every anchor's delay estimated";
    EXPECT_LE(after_rms, 2.0 * 2) << "combined (TX + RX) error: 2 ticks per register";
    EXPECT_LE(run_s, 60.0);
    EXPECT_FALSE(sim.core().publisher().site_config().has_calibration()) << "normal schedule not restored";
  }
  std::filesystem::remove_all(dir);
}

// Paper-room with anchor 0x05 mounted 0.5 m from where the survey says (survey_error_m: configured
// minus true position): the run's result flags it suspect_position and an accept naming it is
// refused by name, with nothing written; the others' delays are still found.
TEST(SimCalibration, AMovedAnchorIsFlaggedAndItsAcceptIsRefused) {
  const std::string dir = TempDir("uwb-calib-moved");
  CosimOptions o;
  o.state_dir = dir;
  o.calibrated = false;
  sim::Scenario sc = ScenarioFromFile(std::string(UWB_SCENARIO_DIR) + "/paper-room.toml");
  sc.sim.antenna_delay_spread_ticks = 30;
  ASSERT_EQ(sc.anchors[3].id, 0x05u);
  sc.anchors[3].survey_error_m = Eigen::Vector3d(0.0, 0.5, 0.0);
  {
    GatewayCosim sim(sc, o);
    ASSERT_TRUE(sim.Start().ok());
    sim.RunUntil(4.0);
    ASSERT_TRUE(AllAcked(sim));
    sim.core().StartCalibration(CalibrationOptions{}, [&](Result<ControlReply> r) { ASSERT_TRUE(r.ok()) << r.status().ToString(); });
    ASSERT_TRUE(RunUntilFinished(sim, sim.now_s() + 60));
    const CalibrationRun& run = *sim.core().calibration();
    ASSERT_EQ(run.state(), CalibrationState::kDone) << run.result().progress.message;
    EXPECT_FALSE(run.result().complete);
    std::string moved_id;
    for (const CalibrationAnchorResult& a : run.result().anchors) {
      std::printf("anchor %s: delay %+.1f ticks, flags '%s' %s\n", a.current.anchor_id.c_str(), a.delay_error_ticks,
                  a.flag_names.c_str(), a.note.c_str());
      if (a.current.device_id == (sim::kDeviceIdBase | 0x05)) {
        moved_id = a.current.anchor_id;
        EXPECT_NE(a.flags & calibration::kFlagSuspectPosition, 0u) << "the moved anchor is not flagged: " << a.note;
        EXPECT_FALSE(a.acceptable);
      }
    }
    ASSERT_FALSE(moved_id.empty());
    const int64_t revision = sim.core().revision();
    Status refused;
    sim.core().AcceptCalibration(run.run_id(), {moved_id}, "operator", [&](Result<ControlReply> r) { refused = r.status(); });
    sim.RunUntil(sim.now_s() + 0.5);
    EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(refused.message()).find("anchor " + moved_id), std::string::npos) << refused.message();
    EXPECT_EQ(sim.core().revision(), revision) << "a refused accept changed the config";
    for (const AnchorRecord& a : sim.core().publisher().survey()) EXPECT_EQ(a.fields.antenna_delay_ticks, 16385);
  }
  std::filesystem::remove_all(dir);
}

// Issue 13 under per-tag scheduling (scheduling.per_tag): paper-room with a second, static tag.
// The run's calibration window is kept out of every tag's planned slot (checked on every TagSchedule
// the scheduler holds while the calibration revision runs), the delays come out as in the site-wide
// test, and both tags keep getting positions during the run at the rates the remaining slots give.
TEST(SimCalibration, PerTagSchedulingRunKeepsTagsRangingOutsideTheCalibrationSlots) {
  const std::string dir = TempDir("uwb-calib-pertag");
  CosimOptions o;
  o.state_dir = dir;
  o.calibrated = false;
  o.site_settings_json = R"({"rate_hz":10,"scheduling":{"per_tag":true,"max_anchors":4}})";
  std::ifstream in(std::string(UWB_SCENARIO_DIR) + "/paper-room.toml");
  std::stringstream text;
  text << in.rdbuf();
  sim::Scenario sc = ScenarioFromText(text.str() + "\n[[tags]]\nid = 0x07\nmotion = \"static\"\nposition = [4.0, 4.5, 1.0]\n");
  sc.sim.antenna_delay_spread_ticks = 30;
  sc.sim.seed = 2024;
  ASSERT_EQ(sc.tags.size(), 2u);
  for (auto& t : sc.tags) t.tx_antenna_delay_ticks = t.rx_antenna_delay_ticks = 16385;
  {
    GatewayCosim sim(sc, o);
    ASSERT_TRUE(sim.Start().ok());
    sim.RunUntil(10.0);
    ASSERT_TRUE(AllAcked(sim)) << "boards not enrolled and configured by 10 s";
    ASSERT_TRUE(sim.core().scheduler().configured()) << "per-tag scheduling is off";
    for (const CosimTagTrack& t : sim.tracks()) ASSERT_FALSE(t.fix_t_ns.empty()) << "tag " << t.tag << " has no fix";

    CalibrationOptions co;
    co.rounds = 10;
    Status started(StatusCode::kInternal, "no answer");
    sim.core().StartCalibration(co, [&](Result<ControlReply> r) { started = r.status(); });
    const double t0 = sim.now_s();
    // Every 10 ms while the calibration revision runs: each tag's planned slot ends before the
    // calibration window.
    size_t checked = 0;
    uint32_t tag_slots = 0, tag_slots_normal = 0, superframe_us = 0;
    while (sim.now_s() < t0 + 60 && !(sim.core().calibration() != nullptr && sim.core().calibration()->finished())) {
      sim.RunUntil(sim.now_s() + 0.01);
      const auto& info = sim.core().publisher().calibration_info();
      const TagScheduler& sched = sim.core().scheduler();
      if (!info || !sim.core().publisher().site_config().has_calibration()) continue;
      tag_slots = info->tag_slots;
      tag_slots_normal = info->tag_slots_normal;
      superframe_us = info->superframe_period_us;
      ASSERT_EQ(sched.frame().superframe_period_us, info->superframe_period_us);
      for (const CosimTagTrack& t : sim.tracks()) {
        const TagScheduler::TagView* v = sched.tag(sim::kDeviceIdBase | t.tag);
        if (v == nullptr || !v->slot) continue;
        const uint32_t end = (sched.frame().reserved_slots + v->slot->slot_index + 1) * sched.frame().slot_length_us;
        EXPECT_LE(end, info->first_slot_start_us) << "tag " << t.tag << " slot " << v->slot->slot_index
                                                   << " overlaps the calibration slots at " << sim.now_s() << " s";
        ++checked;
      }
    }
    ASSERT_TRUE(started.ok()) << started.ToString();
    ASSERT_NE(sim.core().calibration(), nullptr);
    ASSERT_TRUE(sim.core().calibration()->finished()) << "calibration run did not finish";
    const double run_s = sim.now_s() - t0;
    EXPECT_GT(checked, 50u) << "the tags had no planned slot during the run";
    EXPECT_GT(tag_slots, 0u);
    EXPECT_EQ(superframe_us, 100000u) << "5 anchors, 2 tags: the window cuts the superframe's end, no stretch";
    const CalibrationRun& run = *sim.core().calibration();
    ASSERT_EQ(run.state(), CalibrationState::kDone) << run.result().progress.message;
    const CalibrationResult& res = run.result();
    EXPECT_EQ(res.progress.pairs_heard, 10u);
    double after_sq = 0, before_sq = 0;
    for (const CalibrationAnchorResult& a : res.anchors) {
      EXPECT_TRUE(a.acceptable) << a.current.anchor_id << ": " << a.flag_names << " " << a.note;
      const double truth = TrueDelayError(sim.site(), a.current.device_id, a.current.antenna_delay_ticks);
      EXPECT_LE(std::abs(a.delay_error_ticks - truth), 3 * std::max(a.delay_sigma_ticks, 1.0)) << a.current.anchor_id;
      before_sq += truth * truth;
      const double left = TrueDelayError(sim.site(), a.current.device_id, a.proposed_delay_ticks);
      after_sq += left * left;
    }
    const double n = double(res.anchors.size());
    std::printf("calibration (per-tag): run %.2f s, tags kept %u of %u slots per %u us superframe; combined delay "
                "error rms %.1f -> %.1f ticks\n",
                run_s, tag_slots, tag_slots_normal, superframe_us, std::sqrt(before_sq / n), std::sqrt(after_sq / n));
    EXPECT_LE(std::sqrt(after_sq / n), 2.0 * 2);
    EXPECT_FALSE(sim.core().publisher().site_config().has_calibration()) << "normal schedule not restored";
    EXPECT_EQ(sim.core().scheduler().frame().slot_count - sim.core().scheduler().frame().reserved_slots,
              tag_slots_normal) << "the time is given back";
    // Positions during the run: the walker at its moving rate (10 Hz asked), the static tag at
    // its still rate (1 Hz), minus the re-scheduling at the two revisions.
    for (const CosimTagTrack& t : sim.tracks()) {
      size_t during = 0;
      for (int64_t f : t.fix_t_ns) during += double(f) * 1e-9 >= t0 && double(f) * 1e-9 < t0 + run_s;
      std::printf("calibration (per-tag): tag %u had %zu fixes during the %.2f s run (%.1f Hz)\n", t.tag, during, run_s,
                  double(during) / run_s);
      const double asked = t.tag == 0x01 ? 10.0 : 1.0;
      EXPECT_GE(double(during), 0.6 * asked * run_s - 1) << "tag " << t.tag;
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace uwb::testing
