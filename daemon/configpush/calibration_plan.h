// The schedule of a calibration run (issue 13): ConfigPush.calibration added to a site config.
//
// Every anchor of `initiators` gets one calibration slot per superframe, after the tags' slots
// (slot_count x slot_length_us of the push's schedule): long enough for one DS-TWR exchange with
// each of min(n - 1, 12) peers (firmware/app/tdma.h ExchangeDurationUs, the default TwrTiming) plus
// `guard_us`, rounded up to 100 us. When the tags' slots and the calibration slots do not fit the
// superframe it is stretched to their sum rounded up to 1 ms (the tags range at the lower rate for
// the run: "tags keep ranging wherever the schedule allows"). Per-tag scheduling (the discovery
// layout fills the superframe and the tags' TagSchedules name its period) is refused.
// Each initiator needs rounds x ceil((n - 1) / m) slots (m: peers per slot, MaxAnchorsForSlot), one
// per superframe, so the ranging lasts that many superframes.
// Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <vector>

#include "core/common/status.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

struct CalibrationPlanRequest {
  uint32_t run_id = 1;
  uint32_t rounds = 10;                 // 1..1000
  std::vector<uint16_t> initiators;     // short addresses, each in the push's anchors; empty: all
  uint32_t guard_us = 300;
};

struct CalibrationPlanInfo {
  uint32_t superframe_period_us = 0;    // of the calibration revision (maybe stretched)
  uint32_t original_superframe_us = 0;
  uint32_t first_slot_start_us = 0;
  uint32_t slot_length_us = 0;
  uint32_t initiators = 0;
  uint32_t peers_per_slot = 0;
  uint32_t slots_per_initiator = 0;     // rounds x ceil((n - 1) / peers_per_slot)
  double ranging_s = 0;                 // slots_per_initiator x superframe
};

// Adds the plan to `push` (a BuildSiteConfig output: anchors and schedule set). kInvalidArgument
// naming the problem: fewer than 3 anchors, an initiator not in the table, rounds outside
// 1..1000, per-tag scheduling (schedule.frame_divider set), a superframe that would exceed 10 s.
// `push` is changed only when OK.
Result<CalibrationPlanInfo> AddCalibrationPlan(const CalibrationPlanRequest& request, v1::ConfigPush* push);

}  // namespace uwb
