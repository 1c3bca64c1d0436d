// The schedule of a calibration run (issue 13): ConfigPush.calibration added to a site config.
//
// Every anchor of `initiators` gets one calibration slot per superframe, after the tags' slots
// (slot_count x slot_length_us of the push's schedule): long enough for one DS-TWR exchange with
// each of min(n - 1, 12) peers (firmware/app/tdma.h ExchangeDurationUs, the default TwrTiming) plus
// `guard_us`, rounded up to 100 us. When the tags' slots and the calibration slots do not fit the
// superframe it is stretched to their sum rounded up to 1 ms (the tags range at the lower rate for
// the run: "tags keep ranging wherever the schedule allows").
// Per-tag scheduling (the discovery layout: schedule.frame_divider set; `frame` is the
// SchedulerFrame BuildSiteConfig gave) takes one of two layouts for the run:
//   - cut: the calibration window (initiators x slot) takes the end of the superframe, after the
//     last whole frame slot that ends before it: k = min(frame.slot_count, floor((superframe -
//     window) / frame.slot_length_us)) frame slots are kept;
//   - stretch: every frame slot is kept (k = frame.slot_count) and the superframe becomes their sum
//     plus the window, rounded up to 1 ms (*frame's superframe too: each tag's rate is at most
//     1 / superframe for the run).
// It takes the one that serves more of the tags' demand: min(tag slots per second, tags x
// min(moving_hz, 1 / superframe)), `tags` from the request (spatial reuse not counted); cut on a
// tie. first_slot_start_us = k x frame.slot_length_us and *frame's slot_count becomes k, so the
// per-tag planner (TagScheduler, planner slots = k - reserved_slots) gives no tag a slot that
// overlaps a calibration slot; the push's discovery layout ends there too (its slot_count =
// first_slot_start_us / its slot_length). The revision without the plan gives the time back.
// Each initiator needs rounds x ceil((n - 1) / m) slots (m: peers per slot, MaxAnchorsForSlot), one
// per superframe, so the ranging lasts that many superframes.
// Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <vector>

#include "core/common/status.h"
#include "daemon/configpush/site_config.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

struct CalibrationPlanRequest {
  uint32_t run_id = 1;
  uint32_t rounds = 10;                 // 1..1000
  std::vector<uint16_t> initiators;     // short addresses, each in the push's anchors; empty: all
  uint32_t guard_us = 300;
  uint32_t tags = 0;                    // approved tags (per-tag scheduling: their demand)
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
  // Per-tag scheduling only (else 0): the planner's tag slots per superframe during the run and
  // without it.
  uint32_t tag_slots = 0;
  uint32_t tag_slots_normal = 0;
};

// Adds the plan to `push` (a BuildSiteConfig output: anchors and schedule set). kInvalidArgument
// naming the problem: fewer than 3 anchors, an initiator not in the table, rounds outside
// 1..1000, per-tag scheduling (schedule.frame_divider set) without `frame`, a superframe that would
// exceed 10 s. `push` and `*frame` are changed only when OK.
Result<CalibrationPlanInfo> AddCalibrationPlan(const CalibrationPlanRequest& request, v1::ConfigPush* push,
                                               SchedulerFrame* frame = nullptr);

}  // namespace uwb
