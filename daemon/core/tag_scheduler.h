// TagScheduler: per-tag anchor sets, slots and rates (issue 12) — the gateway part that decides, for
// every approved tag, which anchors it ranges with and when, and gets that to the tag as a
// TagSchedule (device.proto) without a new site revision.
//
// Inputs (all on the core thread, each with its Now):
//   - RangeReports: which polled anchors answered (AnchorAnswerStats over answer_window_ns);
//   - server estimates (TagTracking, the window estimator): where the tag is and how sure;
//   - the tag's own PositionReport flags: FILTER_STATUS_STILL picks the still rate of the policy;
//     so does the server's own view: a tag whose server estimates stayed within still_radius_m
//     (+ 2 sigma) for still_after_ns is still (a tag whose tracker never flags it, e.g. one that
//     hears too few clean ranges for its still test); a server estimate that left that radius makes
//     the tag moving whatever its flag says, at once;
//   - TagScheduleAcks, new sessions (a rebooted tag forgot its schedule), config revisions.
// Decisions:
//   - the anchor set: AnchorSetSelector (daemon/scheduling/anchor_set.h) from the last estimate,
//     re-evaluated every choose_interval_ns per tag, with its hysteresis; a tag without a fresh
//     estimate (estimate_timeout_ns) keeps its last set, and a tag that never had one gets the
//     discovery set (the anchors it answered from);
//   - probing: when the ConfigPush discovery slot is shared (more tags known than its
//     SchedulerFrame::discovery_offsets: past 100 tags several tags have each frame offset and
//     collide every time), a tag that runs
//     the revision but has no set yet is not left to it: it gets a slot of its own at the still rate with a probe group, one of the spatially
//     compact groups of max_anchors anchors the table is cut into (the first by its id, so tags
//     spread over the groups), and the next group each probe_dwell_ns that none of them answered.
//     The first answers give it its discovery set as above;
//   - the slot: SlotPlanner (daemon/scheduling/slot_plan.h) with spatial reuse; one tag at a time
//     (Reassign) when its set or rate changes or it moved more than half the planner's motion
//     margin since it was planned, and the whole site every replan_interval_ns (Plan, stable);
//   - the rate: RatePolicy moving_hz / still_hz / floor_hz: still_hz for a tag whose flags say
//     STILL, and for one the server has not placed for a while (unlocated_probe_ns).
// Superframe layout (docs/architecture.md, "Per-tag scheduling"): `reserved_slots` slots at the start
// of every superframe belong to the discovery round (the ConfigPush schedule of every tag, see
// SchedulerFrame and ForDevice in daemon/configpush/site_config.h); the planner's slot i is
// superframe slot reserved_slots + i.
// Output: Send(tag, TagSchedule) right away when a decision changes (so a new set reaches the tag
// within one datagram's latency), retransmitted with RetryBackoff until acked; the sequence starts
// from the wall clock (8 x seconds since 2023-11-14) so it keeps increasing across gateway restarts.
// Thread-safety: none; the core thread only. Time: explicit Now; no clock reads.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <unordered_map>
#include <vector>

#include "daemon/configpush/retry_backoff.h"
#include "daemon/configpush/site_config.h"
#include "daemon/core/clock.h"
#include "daemon/hub/position_update.h"
#include "daemon/scheduling/anchor_set.h"
#include "daemon/scheduling/site_rf.h"
#include "daemon/scheduling/slot_plan.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

struct TagSchedulerOptions {
  AnchorSetSettings sets;
  RatePolicy rates;
  double motion_margin_m = 2.0;            // SlotPlanSettings::motion_margin_m
  bool spatial_reuse = true;
  uint32_t cycle_frames = 10;
  int64_t answer_window_ns = 3'000'000'000;
  int64_t estimate_timeout_ns = 3'000'000'000;
  // A tag that has been placed neither by the server nor by itself (no PositionReport) for
  // estimate_timeout_ns + this (or never, this long after it was first heard) asks for the still
  // rate: a tag anchors cannot see (a pallet inside a rack) keeps probing without holding a moving
  // tag's share of the channel. Its next estimate or report brings the moving rate back (its ranges
  // are re-evaluated every choose_interval_ns meanwhile).
  int64_t unlocated_probe_ns = 5'000'000'000;
  int64_t probe_dwell_ns = 3'000'000'000;
  double still_radius_m = 0.3;
  int64_t still_after_ns = 3'000'000'000;
  int64_t choose_interval_ns = 200'000'000;
  int64_t replan_interval_ns = 10'000'000'000;
  BackoffOptions retry{200'000'000, 5'000'000'000, 0.2};
};



class TagScheduler {
 public:
  using Send = std::function<void(uint64_t tag, const v1::TagSchedule& schedule)>;
  using RateChanged = std::function<void(uint64_t tag, double asked_hz)>;

  TagScheduler(TagSchedulerOptions options, Send send, RateChanged rate_changed = nullptr);

  // The site changed (a new revision: anchors, walls, frame). Every tag is re-planned and gets a
  // schedule for the new revision once it acks that revision (OnConfigApplied). `anchors` are the
  // full AnchorConfig entries (positions, delays, biases) by short address.
  void Configure(uint32_t config_revision, std::vector<v1::AnchorConfig> anchors, SiteRf rf,
                 const SchedulerFrame& frame, bool two_d, const Now& now);
  // Per-tag scheduling off: every input is ignored (tags keep their ConfigPush slots).
  void Disable();
  bool configured() const { return selector_ != nullptr; }

  void OnRangeReport(uint64_t tag, const v1::RangeReport& report, const Now& now);
  void OnServerEstimate(uint64_t tag, const PositionEstimate& estimate, const Now& now);
  void OnTagFlags(uint64_t tag, uint32_t filter_status, const Now& now);
  void OnAck(uint64_t tag, const v1::TagScheduleAck& ack, const Now& now);
  // The tag runs `revision` (its ConfigAck or Heartbeat): a schedule for the current revision is
  // (re)sent if it does not have one.
  void OnConfigApplied(uint64_t tag, uint32_t revision, const Now& now);
  // A new session: the tag (re)booted or re-keyed and may have lost its schedule.
  void OnSession(uint64_t tag, const Now& now);
  void Forget(uint64_t tag);

  void Tick(const Now& now);
  int64_t next_due_ns() const;

  struct TagView {
    std::vector<uint16_t> anchors;
    std::optional<SlotAssignment> slot;  // planner slot (superframe slot = reserved + index)
    double asked_hz = 0;
    bool located = false;
    bool still = false;
    uint32_t sequence = 0;          // last sent (0: none)
    uint32_t acked_sequence = 0;
    uint32_t set_changes = 0;
    uint32_t refused = 0;           // INVALID acks
  };
  const TagView* tag(uint64_t id) const;
  const SlotPlan& plan() const { return plan_; }
  const SchedulerFrame& frame() const { return frame_; }
  uint32_t config_revision() const { return revision_; }
  struct Counters {
    uint64_t schedules_sent = 0, retransmissions = 0, acks = 0, stale = 0, invalid = 0, replans = 0;
  };
  const Counters& counters() const { return counters_; }
  // Decision-to-ack latency (ns) of the last kLatencyRing applied schedules (a ring; order lost):
  // from the moment a changed set, slot or rate was decided to the tag's APPLIED ack, so it
  // includes waiting for the tag's revision, retransmissions and both network legs.
  static constexpr size_t kLatencyRing = 4096;
  const std::vector<int64_t>& ack_latencies_ns() const { return latencies_; }

 private:
  struct Answer {
    int64_t t_ns;
    uint16_t anchor;
    bool ok;
  };
  struct Entry {
    TagView view;
    std::deque<Answer> answers;
    AnchorSetState set_state;
    Eigen::Vector3d position{0, 0, 0};
    Eigen::Vector3d planned_position{0, 0, 0};
    double sigma_m = 0;
    double planned_sigma_m = 0;
    int64_t estimate_ns = INT64_MIN / 2;
    int64_t heard_since_ns = INT64_MIN / 2;  // its first RangeReport
    int64_t tag_report_ns = INT64_MIN / 2;   // its last PositionReport (a fix of its own)
    bool tag_still = false;                   // its last PositionReport's STILL flag
    // The server's still test: where and when the tag last left still_radius_m.
    Eigen::Vector3d rest_position{0, 0, 0};
    int64_t rest_since_ns = INT64_MIN / 2;
    bool server_still = false;
    int probe_group = -1;  // probing: its probe group (index into probe_groups_), else -1
    int64_t probe_since_ns = 0;
    int64_t next_choose_ns = 0;
    uint32_t applied_revision = 0;  // the config revision the tag reported running
    RetryBackoff backoff{BackoffOptions{}};
    bool pending = false;          // view.sequence not acked yet
    int64_t decided_ns = 0;        // when the pending schedule was decided
  };

  Entry& Get(uint64_t id);
  void Evaluate(uint64_t id, Entry& e, const Now& now);
  void BuildProbeGroups(const std::vector<PlannedAnchor>& anchors, size_t group_size);
  void StartProbe(uint64_t id, Entry& e, size_t group, const Now& now);
  // The asked rate becomes `asked_hz`; tells RateChanged when it differs from the current one.
  void SetAsked(uint64_t id, Entry& e, double asked_hz);
  // The probe group a tag starts probing with: spreads tags over the groups by id.
  size_t FirstProbeGroup(uint64_t id) const;
  bool Fresh(const Entry& e, const Now& now) const;
  bool DiscoveryShared() const { return tags_.size() > frame_.discovery_offsets; }
  static bool Still(const Entry& e) { return e.tag_still || e.server_still; }
  double AskedRate(const Entry& e, bool fresh, const Now& now) const;
  std::vector<AnchorAnswerStats> StatsOf(const Entry& e) const;
  TagDemand DemandOf(uint64_t id, const Entry& e) const;
  std::vector<TagDemand> Demands() const;
  void Replan(const Now& now);
  void Reassign(uint64_t id, const Now& now);
  void Push(uint64_t id, Entry& e, const Now& now);
  void Transmit(uint64_t id, Entry& e);
  uint32_t NextSequence(const Now& now);

  TagSchedulerOptions options_;
  Send send_;
  RateChanged rate_changed_;
  uint32_t revision_ = 0;
  std::unordered_map<uint16_t, v1::AnchorConfig> anchors_;
  std::vector<std::vector<uint16_t>> probe_groups_;  // spatially compact, max_anchors each
  std::unique_ptr<AnchorSetSelector> selector_;
  std::unique_ptr<SlotPlanner> planner_;
  SchedulerFrame frame_;
  SlotPlan plan_;
  std::unordered_map<uint64_t, Entry> tags_;
  int64_t next_replan_ns_ = INT64_MAX;
  uint32_t last_sequence_ = 0;
  v1::TagSchedule msg_;
  Counters counters_;
  std::vector<int64_t> latencies_;
  size_t latency_next_ = 0;
};

}  // namespace uwb
