// mcu_tag_exchange: the tag role on the MCU. A TagApp (TagRanging + the EKF TagTracker, the
// firmware's own code) ranges to four AnchorResponders over LoopbackAir, driven the way Board drives
// it (round start timer, then OnEvent with the timeouts it returns), 10 Hz rounds in the default
// 3 ms slot, 2 s of simulated time with each method in turn (one-to-many DS-TWR, DS-TWR, SS-TWR;
// switched between rounds). Checks per method, printing every measured number:
//   * at least 18 rounds produced ranges; the last RangeReport names the anchors of the round (all
//     four, or as many as the slot fits), each OK and within kRangeToleranceM of the true distance
//     (the air is noiseless, clocks do not drift);
//   * the tracker has a fix within kFixToleranceM of the true position, and TagApp's PositionReport
//     carries it;
//   * the instruction count of one EKF range update (TagTracker::Update on a static tag with a fix,
//     mean of kMeasuredUpdates): SysTick ticks calibrated against a loop of known instruction count;
//     meaningful only under qemu -icount (fixed instructions per virtual ns; docs/mcu.md).
// Exit status 0 only when every check passed.
#include <cmath>
#include <cstdio>

#include "core/estimation/anchor_table.h"
#include "core/estimation/tag_tracker.h"
#include "firmware/app/anchor_responder.h"
#include "firmware/app/board_config.h"
#include "firmware/app/tag_app.h"
#include "firmware/app/uplink_sink.h"
#include "firmware/mcu/platform/platform.h"
#include "firmware/mcu/platform/semihost.h"
#include "firmware/mcu/testing/loopback_air.h"

namespace uwb::mcu {
namespace {

constexpr size_t kAnchors = 4;
constexpr double kTag[3] = {2.0, 3.0, 1.2};
// A 6 m x 8 m room, one anchor low (coplanar anchors leave the height ambiguous).
constexpr double kAnchorPos[kAnchors][3] = {{0, 0, 2.5}, {6, 0, 2.4}, {6, 8, 2.6}, {0, 8, 0.8}};
constexpr uint16_t kAnchorIds[kAnchors] = {0x0011, 0x0012, 0x0013, 0x0014};
constexpr uint16_t kTagAddress = 0x0101;
constexpr uint16_t kPan = 0xDECA;
constexpr uint16_t kAntennaDelay = 16385;
// 2.05 s per method: 20 rounds, and the phase ends between two (rounds start every 100 ms).
constexpr int64_t kPhasePs = 2'050'000'000'000;
constexpr uint32_t kMinRoundsPerPhase = 18;
struct Phase {
  RangingMethod method;
  const char* name;
  uint8_t min_anchors_per_round;  // what the default 3 ms slot fits (MaxAnchorsForSlot, tdma.h)
};
constexpr Phase kPhases[] = {
    {RangingMethod::kOneToManyDsTwr, "one-to-many DS-TWR", 4},
    {RangingMethod::kDsTwr, "DS-TWR", 1},
    {RangingMethod::kSsTwr, "SS-TWR", 4},
};
constexpr double kRangeToleranceM = 0.02;
constexpr double kFixToleranceM = 0.10;
constexpr int kWarmupUpdates = 200;
constexpr int kMeasuredUpdates = 400;
constexpr uint32_t kCalibrationIterations = 100000;  // 2 instructions each

void Print(const char* s) { SemihostWrite(s); }

// Keeps the last report of each kind TagApp queued (always accepting: no gateway link here).
class ReportRecorder final : public UplinkSink {
 public:
  bool accepting_reports() const override { return true; }
  Status Queue(const uwb_v1_UplinkMessage& item) override {
    if (item.which_item == uwb_v1_UplinkMessage_range_report_tag) {
      range = item.item.range_report;
      ++ranges;
    } else if (item.which_item == uwb_v1_UplinkMessage_position_report_tag) {
      position = item.item.position_report;
      ++positions;
    }
    return Status::Ok();
  }
  Status Flush() override {
    ++flushes;
    return Status::Ok();
  }
  uwb_v1_RangeReport range = uwb_v1_RangeReport_init_zero;
  uwb_v1_PositionReport position = uwb_v1_PositionReport_init_zero;
  uint32_t ranges = 0, positions = 0, flushes = 0;
};

// The tag's event loop, as Board runs it: a timer for the next round's start, then the round's
// own timeouts.
class TagNode final : public hal::RadioEventSink, public hal::TimerSink {
 public:
  TagNode(hal::Radio* radio, hal::Clock* clock, UplinkSink* reports) : app_(radio, reports), clock_(clock) {}
  TagApp& app() { return app_; }
  void Begin() {
    clock_->SetTimerSink(this);
    ScheduleRound(clock_->NowNs());
  }
  void OnRadioEvent(hal::RadioEvent event) override {
    if (!app_.ranging().busy()) return;
    After(app_.OnEvent(event, clock_->NowNs()));
  }
  void OnTimer() override {
    const int64_t now = clock_->NowNs();
    if (round_due_) {
      round_due_ = false;
      After(app_.StartRound(now));
    } else if (app_.ranging().busy()) {
      After(app_.OnEvent(hal::RadioEvent::kTimeout, now));
    }
  }

 private:
  void ScheduleRound(int64_t now_ns) {
    round_due_ = true;
    clock_->SetTimer(app_.NextRoundNs(now_ns + 1));
  }
  void After(uint32_t timeout_us) {
    const int64_t now = clock_->NowNs();
    if (!app_.ranging().busy()) {
      ScheduleRound(now);
    } else if (timeout_us == kNoTimeout) {
      clock_->CancelTimer();
    } else {
      clock_->SetTimer(now + int64_t{timeout_us} * 1000);
    }
  }
  TagApp app_;
  hal::Clock* clock_;
  bool round_due_ = false;
};

class AnchorNode final : public hal::RadioEventSink, public hal::TimerSink {
 public:
  AnchorNode(hal::Radio* radio, hal::Clock* clock) : responder_(radio), clock_(clock) {}
  void Begin(uint16_t address) {
    clock_->SetTimerSink(this);
    After(responder_.Start({address, kPan, kAntennaDelay}));
  }
  void OnRadioEvent(hal::RadioEvent event) override { After(responder_.OnEvent(event)); }
  void OnTimer() override { After(responder_.OnEvent(hal::RadioEvent::kTimeout)); }
  const AnchorResponder& responder() const { return responder_; }

 private:
  void After(uint32_t timeout_us) {
    if (timeout_us == kNoTimeout) {
      clock_->CancelTimer();
    } else {
      clock_->SetTimer(clock_->NowNs() + int64_t{timeout_us} * 1000);
    }
  }
  AnchorResponder responder_;
  hal::Clock* clock_;
};

double Distance(const double* a, double x, double y, double z) {
  return std::sqrt((a[0] - x) * (a[0] - x) + (a[1] - y) * (a[1] - y) + (a[2] - z) * (a[2] - z));
}

int g_failures = 0;
void Check(bool ok, const char* what) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s %s\n", ok ? "[  OK  ]" : "[FAILED]", what);
  Print(buf);
  if (!ok) ++g_failures;
}

BoardConfig MakeConfig() {
  BoardConfig c;
  c.revision = 1;
  c.anchor_count = kAnchors;
  for (size_t i = 0; i < kAnchors; ++i) {
    c.anchors[i].id = kAnchorIds[i];
    c.anchors[i].x_m = float(kAnchorPos[i][0]);
    c.anchors[i].y_m = float(kAnchorPos[i][1]);
    c.anchors[i].z_m = float(kAnchorPos[i][2]);
  }
  return c;  // one-to-many DS-TWR, 10 Hz, default PHY and filter
}

// Static storage: the images have no heap and a 16 KiB stack.
LoopbackAir g_air({});
ReportRecorder g_reports;

// The last RangeReport of a phase: every measurement OK and within kRangeToleranceM of the truth.
void CheckLastRangeReport(size_t expected_anchors) {
  char buf[200];
  const uwb_v1_RangeReport& r = g_reports.range;
  std::snprintf(buf, sizeof buf, "last RangeReport has %u of %u anchors", unsigned(r.measurements_count),
                unsigned(expected_anchors));
  Check(r.measurements_count == expected_anchors, buf);
  for (size_t i = 0; i < r.measurements_count && i < kAnchors; ++i) {
    const uwb_v1_RangeMeasurement& m = r.measurements[i];
    int k = -1;
    for (size_t j = 0; j < kAnchors; ++j) {
      if (kAnchorIds[j] == m.anchor_id) k = int(j);
    }
    const double truth = k < 0 ? 0 : Distance(kAnchorPos[k], kTag[0], kTag[1], kTag[2]);
    const double err = double(m.range_m) - truth;
    std::snprintf(buf, sizeof buf, "anchor 0x%04lx range %.4f m true %.4f m error %+.4f m status %d\n",
                  (unsigned long)m.anchor_id, double(m.range_m), truth, err, int(m.status));
    Print(buf);
    Check(k >= 0 && m.status == uwb_v1_RangeStatus_RANGE_STATUS_OK && std::fabs(err) < kRangeToleranceM,
          "range OK and within 2 cm of the true distance");
  }
}

void CheckFix(const TagApp& app) {
  char buf[200];
  Check(app.tracker().has_fix(), "EKF has a fix");
  const TrackState st = app.tracker().state();
  const double fix_err = Distance(kTag, double(st.position.x()), double(st.position.y()), double(st.position.z()));
  std::snprintf(buf, sizeof buf, "EKF fix (%.4f, %.4f, %.4f) m, true (%.2f, %.2f, %.2f), error %.4f m\n",
                double(st.position.x()), double(st.position.y()), double(st.position.z()), kTag[0], kTag[1],
                kTag[2], fix_err);
  Print(buf);
  Check(fix_err < kFixToleranceM, "EKF fix within 10 cm of the true position");
  const uwb_v1_PositionReport& p = g_reports.position;
  Check(g_reports.positions > 0 && Distance(kTag, p.x_m, p.y_m, p.z_m) < kFixToleranceM,
        "PositionReport carries the fix");
}

void RunExchange() {
  char buf[200];
  BoardConfig config = MakeConfig();
  LoopbackRadio* tag_radio = g_air.AddRadio(kTag[0], kTag[1], kTag[2], 0x12'3456'7890ull);
  static TagNode tag(tag_radio, g_air.AddClock(), &g_reports);
  Check(tag_radio->Configure(config.phy).ok(), "tag radio configured");
  tag_radio->SetAntennaDelays(kAntennaDelay, kAntennaDelay);
  tag_radio->SetEventSink(&tag);

  static AnchorNode* anchors[kAnchors];
  static LoopbackRadio* anchor_radios[kAnchors];
  for (size_t i = 0; i < kAnchors; ++i) {
    // Each anchor's device clock starts elsewhere in the 40-bit range (one near the wrap).
    anchor_radios[i] = g_air.AddRadio(kAnchorPos[i][0], kAnchorPos[i][1], kAnchorPos[i][2],
                                      0xFF'FFF0'0000ull * (i + 1) / kAnchors);
    Check(anchor_radios[i]->Configure(config.phy).ok(), "anchor radio configured");
    anchor_radios[i]->SetAntennaDelays(kAntennaDelay, kAntennaDelay);
  }
  static AnchorNode a0(anchor_radios[0], g_air.AddClock()), a1(anchor_radios[1], g_air.AddClock()),
      a2(anchor_radios[2], g_air.AddClock()), a3(anchor_radios[3], g_air.AddClock());
  anchors[0] = &a0;
  anchors[1] = &a1;
  anchors[2] = &a2;
  anchors[3] = &a3;
  for (size_t i = 0; i < kAnchors; ++i) {
    anchor_radios[i]->SetEventSink(anchors[i]);
    anchors[i]->Begin(kAnchorIds[i]);
  }

  // One phase per ranging method, switched between rounds as a ConfigPush would be.
  TagApp& app = tag.app();
  for (size_t ph = 0; ph < sizeof kPhases / sizeof kPhases[0]; ++ph) {
    const Phase& phase = kPhases[ph];
    for (int i = 0; i < 100 && app.ranging().busy(); ++i) g_air.Run(g_air.now_ps() + 1'000'000'000);
    Check(!app.ranging().busy(), "tag between rounds at the phase change");
    config.method = phase.method;
    app.Configure(config, kTagAddress, kPan, kAntennaDelay);
    if (ph == 0) tag.Begin();
    g_reports = ReportRecorder{};
    const uint32_t rounds_before = app.rounds_with_ranges();
    const uint32_t sent_before = tag_radio->frames_sent(), received_before = tag_radio->frames_received();
    Check(g_air.Run(g_air.now_ps() + kPhasePs), "loopback air ran the phase without overflowing its event table");
    const uint32_t rounds = app.rounds_with_ranges() - rounds_before;
    std::snprintf(buf, sizeof buf,
                  "%s, 2 s: %lu rounds with ranges, tag sent %lu frames and received %lu; reports: %lu range, "
                  "%lu position\n",
                  phase.name, (unsigned long)rounds, (unsigned long)(tag_radio->frames_sent() - sent_before),
                  (unsigned long)(tag_radio->frames_received() - received_before), (unsigned long)g_reports.ranges,
                  (unsigned long)g_reports.positions);
    Print(buf);
    Check(rounds >= kMinRoundsPerPhase, "at least 18 rounds with ranges in 2 s");
    CheckLastRangeReport(app.ranging().settings().anchor_count);
    Check(app.ranging().settings().anchor_count >= phase.min_anchors_per_round, "anchors per round as the slot allows");
    CheckFix(app);
  }
  uint32_t answered = 0;
  for (const AnchorNode* a : anchors) answered += a->responder().counters().polls_answered;
  std::snprintf(buf, sizeof buf, "anchors answered %lu polls\n", (unsigned long)answered);
  Print(buf);
}

// Mean instructions of TagTracker::Update on a static tag with a fix: epochs of 4 exact ranges with
// one time stamp (as TagApp feeds a round), 10 Hz.
void MeasureEkfUpdate() {
  char buf[200];
  static AnchorTable table;
  for (size_t i = 0; i < kAnchors; ++i) {
    table.Add(kAnchorIds[i], Vector3(Scalar(kAnchorPos[i][0]), Scalar(kAnchorPos[i][1]), Scalar(kAnchorPos[i][2])), 0)
        .IgnoreError();  // four distinct ids: cannot fail
  }
  static TagTracker tracker(&table, FilterSettings{});
  // The ranges are computed here, outside the timed loop (double arithmetic is soft float here).
  Scalar ranges[kAnchors];
  for (size_t i = 0; i < kAnchors; ++i) ranges[i] = Scalar(Distance(kAnchorPos[i], kTag[0], kTag[1], kTag[2]));
  int64_t t_ns = 0;
  int fused = 0;
  auto update = [&](int n) {
    const MeasurementStatus s = tracker.Update({t_ns, uint16_t(n % kAnchors), ranges[n % kAnchors], Scalar(2)});
    if (n % kAnchors == kAnchors - 1) t_ns += 100'000'000;
    return s.result == MeasurementResult::kFused;
  };
  for (int n = 0; n < kWarmupUpdates; ++n) update(n);
  Check(tracker.has_fix(), "benchmark tracker has a fix after warm-up");

  CycleCounterStart();
  uint32_t c0 = CycleCounterRead();
  RunInstructionLoop(kCalibrationIterations);
  const uint32_t cal_ticks = TicksBetween(c0, CycleCounterRead());
  c0 = CycleCounterRead();
  for (int n = kWarmupUpdates; n < kWarmupUpdates + kMeasuredUpdates; ++n) fused += update(n) ? 1 : 0;
  const uint32_t ekf_ticks = TicksBetween(c0, CycleCounterRead());
  Check(cal_ticks > 0, "SysTick advances (qemu -icount)");
  const double instr_per_tick = cal_ticks > 0 ? 2.0 * kCalibrationIterations / cal_ticks : 0;
  std::snprintf(buf, sizeof buf,
                "calibration: %lu instructions in %lu SysTick ticks (%.2f instructions per tick)\n",
                (unsigned long)(2 * kCalibrationIterations), (unsigned long)cal_ticks, instr_per_tick);
  Print(buf);
  std::snprintf(buf, sizeof buf,
                "EKF range update (TagTracker::Update, %d updates, %d fused): %lu ticks, %.0f instructions per update\n",
                kMeasuredUpdates, fused, (unsigned long)ekf_ticks, ekf_ticks * instr_per_tick / kMeasuredUpdates);
  Print(buf);
  Check(fused == kMeasuredUpdates, "every measured update was fused");
}

}  // namespace
}  // namespace uwb::mcu

extern "C" int uwb_mcu_main() {
  using namespace uwb::mcu;
  char sizes[200];
  std::snprintf(sizes, sizeof sizes,
                "static RAM of the parts: TagApp %lu B (of which TagTracker %lu B), AnchorResponder %lu B, "
                "LoopbackAir %lu B\n",
                (unsigned long)sizeof(uwb::TagApp), (unsigned long)sizeof(uwb::TagTracker),
                (unsigned long)sizeof(uwb::AnchorResponder), (unsigned long)sizeof(LoopbackAir));
  Print(sizes);
  RunExchange();
  MeasureEkfUpdate();
  char buf[120];
  std::snprintf(buf, sizeof buf, "stack used %lu of %lu bytes; %d check(s) failed\n",
                (unsigned long)StackUsedBytes(), (unsigned long)StackSizeBytes(), g_failures);
  Print(buf);
  return g_failures == 0 ? 0 : 1;
}
