// SlotPlanner: the TDMA plan of a site with per-tag anchor sets, spatial reuse and adaptive rates
// (issue 12).
//
// Time is cut into superframes of superframe_period_us (default 100 ms), each of slot_count slots
// of slot_length_us; cycle_frames superframes (default 10, so 1 s) make a cycle. A tag's assignment
// is (slot_index, frame_divider n, frame_offset o): it ranges in slot `slot_index` of every
// superframe whose number k (k = floor(t / superframe_period), on the shared time base) has
// k % n == o. Its rate is 1 / (n x superframe_period). n divides cycle_frames, so the plan repeats
// every cycle. A cell is one (slot, superframe-in-cycle).
// Rate levels: the planner uses a chain of dividers each dividing the next, so that patterns nest
// (a slower pattern's cells lie inside one faster pattern, no fragmentation: 2 and 5 do not nest):
// the prime factors of cycle_frames ascending, 1, 2, 10 for the default (10, 5, 1 Hz), then those of
// a lengthening (x 2: 20, 0.5 Hz). "One step" of fairness is one level of this chain.
//
// Spatial reuse: several tags may use the same cell when CanShare() holds for every pair of them.
// CanShare(a, b) is a proof from the link budget (SiteRf), not a guess:
//   - both tags are located (a discovery tag never shares) and their anchor sets are disjoint;
//   - each tag may be anywhere within position_margin_m(tag) = 3 sigma + motion_margin_m of its
//     estimate (the planner takes the worst point of that disc for every link below);
//   - for every receiver of a's exchange (tag a, hearing its anchors; each anchor of a, hearing
//     tag a) and every transmitter of b's exchange (tag b, b's anchors), and the other way round:
//     b's transmitter does not Disturb() a's receiver, or, with capture on, a's wanted frame
//     Captures() the sum of all of b's transmitters at that receiver.
// Rates: each tag asks for asked_hz (its rate policy: moving / still) and has a floor_hz. The
// planner first gives every tag its floor rate, then raises rates fairly (max-min: the tags with the
// lowest share of their asked rate first) while cells are left, never above asked_hz. A tag the
// floor cannot be met for (the channel is over-full even at floor rates) is reported in
// `starved`, never silently dropped: it keeps the lowest rate the cycle allows. When not even every
// tag fits once per cycle, the planner lengthens the cycle (cycle_frames x 2, 5, 10, up to
// max_cycle_frames; SlotPlan.cycle_frames says which) so that every tag still gets a (lower than
// floor) rate, and raises rates max-min fairly from there; a tag that fits nowhere even then has no
// entry in `tags` and is listed in `starved`.
// Upgrade order: tags below their floor first (lowest rate / floor first), then the lowest rate /
// asked. Placement: best fit (the free choice of slot and offset whose cells already hold the most
// exchanges it may share with; ties: the one whose next-faster enclosing pattern is fullest),
// slot-major, so still tags spread over the superframes of a cycle and leave whole lanes free.
// After the upgrades the rates are repacked (placed afresh, fastest first, which leaves no holes
// with nesting patterns) and upgraded again while that gains (at most 4 rounds).
// Interference adds up: a cell with three or more exchanges needs more than the pairwise proof.
// The planner keeps, per pair, the load of b on a = the most, over a's receivers, of the power of
// all of b's transmitters there (the bounds above) over what that receiver tolerates (below the
// Disturbs threshold, or with capture what a's wanted frame still Captures, if more); a cell is
// used only if, for every exchange in it, the loads of the others on it sum below 1 (a sum of
// maxima over receivers, so a bound on the real sum at each receiver). CanShare(a, b) is this
// rule for a cell of two; it also refuses a single transmitter's power that the contract above
// would let through when several of b's transmitters together reach the threshold.
// Fairness rule of the upgrades: a tag is not raised more than one level above a tag it cannot
// share with that could not be raised (so conflicting tags differ by at most one level).
// Stability: Plan() keeps a tag's previous assignment (when it is still valid and its rate is
// unchanged), so a re-plan changes the schedules of few tags. With a previous plan the rates are
// planned twice, without and with each tag's previous cells preferred by every placement (and, at
// equal max-min keys, previously faster tags upgraded first); each result is then placed again
// with the previous cells kept where the rate is the same (a tag that no longer fits takes the lane
// with the fewest slower blockers, which are placed again after it). Of the two, the one with fewer
// starved tags wins, then the one with a total rate more than 5 % higher, else the one keeping
// more assignments. Reassign() re-plans one tag (its set or rate changed) without
// touching the others' assignments unless it must: it takes the fastest level that fits (up to
// asked_hz); below its floor, up to 16 tags it cannot share with and that are above their own
// floor are slowed one level each (highest rate / asked first); if it fits nowhere, others are
// slowed below their floor and the cycle lengthened (placed patterns keep their cells). The other
// tags' placements are taken as they are, not proved again (that is Plan()'s job, and keeps
// Reassign fast): call Reassign for every tag whose demand changed (position beyond its margin,
// sigma, set, rate), and Plan() now and then. Entries of
// tags not in `tags` are removed (and not reported, except `device_id`'s); tags in `tags` that have
// no entry (not reassigned yet) stay without one and are listed in `starved`.
// Bad input: tags after the first with the same device_id are ignored; a tag with a non-finite
// position or sigma is treated as not located; an anchor id the planner does not know makes its
// tag unsharable.
//
// Units: microseconds, hertz, metres. The planner is immutable after construction and thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "daemon/scheduling/anchor_set.h"
#include "daemon/scheduling/site_rf.h"

namespace uwb {

struct RatePolicy {
  double moving_hz = 10.0;
  double still_hz = 1.0;
  double floor_hz = 1.0;  // never below, while the channel allows (see `starved`)
};

struct TagDemand {
  uint64_t device_id = 0;
  double asked_hz = 10.0;
  double floor_hz = 1.0;
  bool located = false;                 // position/sigma_m mean something
  Eigen::Vector3d position{0, 0, 0};    // site frame, m
  double sigma_m = 0;                   // horizontal 1-sigma of the estimate, m
  std::vector<uint16_t> anchors;        // its anchor set; empty = discovery (all anchors)
};

struct SlotPlanSettings {
  uint32_t superframe_period_us = 100000;
  uint32_t slot_length_us = 5000;       // from PlanTdma for max set size (tdma_plan.h)
  uint32_t slot_count = 0;              // slots the planner may use; 0: superframe / slot_length
  uint32_t cycle_frames = 10;
  bool spatial_reuse = true;
  double motion_margin_m = 2.0;         // added to 3 sigma: how far a tag may move before a re-plan
  size_t max_tags_per_cell = 32;
  uint32_t max_cycle_frames = 100;      // longest cycle when over-full (RangingSchedule.frame_divider <= 100)
};

struct SlotAssignment {
  uint32_t slot_index = 0;
  uint32_t frame_divider = 1;
  uint32_t frame_offset = 0;
  double rate_hz = 0;  // 1e6 / (frame_divider * superframe_period_us)

  friend bool operator==(const SlotAssignment&, const SlotAssignment&) = default;
};

struct SlotPlan {
  uint32_t superframe_period_us = 0;
  uint32_t slot_count = 0;
  uint32_t slot_length_us = 0;
  uint32_t cycle_frames = 0;
  std::unordered_map<uint64_t, SlotAssignment> tags;
  std::vector<uint64_t> starved;  // tags below their floor rate
  double total_rate_hz = 0;       // sum of the tags' rates (position updates per second)
  double reuse_factor = 0;        // tag-exchanges per occupied cell, mean
};

class SlotPlanner {
 public:
  SlotPlanner(SiteRf rf, std::vector<PlannedAnchor> anchors, SlotPlanSettings settings);

  // Whole-site plan. `previous` (may be null) is kept where still valid.
  SlotPlan Plan(std::span<const TagDemand> tags, const SlotPlan* previous) const;
  // Re-plans one tag in *plan (its demand changed or it is new); `tags` are all current demands
  // (including it). Returns the ids of every tag whose assignment changed (usually just this one).
  std::vector<uint64_t> Reassign(std::span<const TagDemand> tags, uint64_t device_id, SlotPlan* plan) const;
  // The link-budget proof that a and b may range at the same time (see the header comment).
  bool CanShare(const TagDemand& a, const TagDemand& b) const;

  const SlotPlanSettings& settings() const { return settings_; }
  // Slots the planner uses: settings.slot_count, or superframe_period_us / slot_length_us when 0
  // (at least 1).
  uint32_t SlotCount() const;

 private:
  friend class SlotPlanContext;
  SiteRf rf_;
  std::vector<PlannedAnchor> anchors_;
  SlotPlanSettings settings_;
  std::unordered_map<uint16_t, int> anchor_index_;
  std::vector<double> anchor_rx_dbm_;  // anchors x anchors, RxPowerDbm between them
};

}  // namespace uwb
