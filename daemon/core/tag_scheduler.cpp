#include "daemon/core/tag_scheduler.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <unordered_set>

#include <spdlog/spdlog.h>

namespace uwb {
namespace {

constexpr int64_t kSequenceEpochS = 1'700'000'000;  // 2023-11-14

double HorizontalSigma(const Matrix3& cov) {
  Eigen::Matrix2d xy;
  xy << double(cov(0, 0)), double(cov(0, 1)), double(cov(1, 0)), double(cov(1, 1));
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(xy, Eigen::EigenvaluesOnly);
  const double v = es.eigenvalues().maxCoeff();
  return std::isfinite(v) && v > 0 ? std::sqrt(v) : 0.0;
}

}  // namespace

TagScheduler::TagScheduler(TagSchedulerOptions options, Send send, RateChanged rate_changed)
    : options_(options), send_(std::move(send)), rate_changed_(std::move(rate_changed)) {}

void TagScheduler::Configure(uint32_t config_revision, std::vector<v1::AnchorConfig> anchors, SiteRf rf,
                             const SchedulerFrame& frame, bool two_d, const Now& now) {
  revision_ = config_revision;
  frame_ = frame;
  anchors_.clear();
  std::vector<PlannedAnchor> planned;
  for (const v1::AnchorConfig& a : anchors) {
    anchors_[static_cast<uint16_t>(a.id())] = a;
    planned.push_back({static_cast<uint16_t>(a.id()), Eigen::Vector3d(a.x_m(), a.y_m(), a.z_m())});
  }
  // The site's scheduling settings (carried by the frame) over the options' defaults.
  options_.rates.moving_hz = frame.moving_hz;
  options_.rates.still_hz = std::min(frame.still_hz, frame.moving_hz);
  options_.rates.floor_hz = std::min(frame.floor_hz, options_.rates.still_hz);
  options_.motion_margin_m = frame.motion_margin_m;
  AnchorSetSettings sets = options_.sets;
  sets.two_d = two_d;
  sets.max_anchors = std::min<size_t>(frame.max_anchors, kMaxTagSetAnchors);
  sets.min_anchors = std::min(sets.min_anchors, sets.max_anchors);
  selector_ = std::make_unique<AnchorSetSelector>(rf, planned, sets);
  SlotPlanSettings slots;
  slots.superframe_period_us = frame.superframe_period_us;
  slots.slot_length_us = frame.slot_length_us;
  slots.slot_count = frame.slot_count > frame.reserved_slots ? frame.slot_count - frame.reserved_slots : 1;
  slots.cycle_frames = options_.cycle_frames;
  slots.spatial_reuse = options_.spatial_reuse;
  slots.motion_margin_m = options_.motion_margin_m;
  BuildProbeGroups(planned, sets.max_anchors);
  planner_ = std::make_unique<SlotPlanner>(std::move(rf), std::move(planned), slots);
  plan_ = SlotPlan{};
  // Sets chosen for the old survey may name anchors that are gone: every tag chooses again.
  for (auto& [id, e] : tags_) {
    e.view.anchors.clear();
    e.view.slot.reset();
    e.set_state = AnchorSetState{};
    e.pending = false;
    e.backoff.Stop();
    e.next_choose_ns = now.mono_ns;
    e.probe_group = -1;
  }
  next_replan_ns_ = now.mono_ns + options_.replan_interval_ns;
}

namespace {

// Lowest x first, then lowest y: the order BuildProbeGroups seeds its groups in.
bool WestThenSouth(const PlannedAnchor* a, const PlannedAnchor* b) {
  return a->position.x() != b->position.x() ? a->position.x() < b->position.x()
                                            : a->position.y() < b->position.y();
}

}  // namespace

void TagScheduler::BuildProbeGroups(const std::vector<PlannedAnchor>& anchors, size_t group_size) {
  // Greedy from the south-west: the first unassigned anchor (lowest x, then y) and its nearest
  // unassigned neighbours make a group.
  probe_groups_.clear();
  std::vector<const PlannedAnchor*> left;
  for (const PlannedAnchor& a : anchors) left.push_back(&a);
  std::sort(left.begin(), left.end(), WestThenSouth);
  const size_t size = std::max<size_t>(group_size, 1);
  while (!left.empty()) {
    const Eigen::Vector3d seed = left.front()->position;
    std::stable_sort(left.begin(), left.end(), [&](const PlannedAnchor* a, const PlannedAnchor* b) {
      return (a->position - seed).head<2>().norm() < (b->position - seed).head<2>().norm();
    });
    const size_t n = std::min(size, left.size());
    std::vector<uint16_t> group;
    for (size_t i = 0; i < n; ++i) group.push_back(left[i]->id);
    std::sort(group.begin(), group.end());
    probe_groups_.push_back(std::move(group));
    left.erase(left.begin(), left.begin() + static_cast<std::ptrdiff_t>(n));
    std::sort(left.begin(), left.end(), WestThenSouth);
  }
}

void TagScheduler::SetAsked(uint64_t id, Entry& e, double asked_hz) {
  if (asked_hz == e.view.asked_hz) return;
  e.view.asked_hz = asked_hz;
  if (rate_changed_) rate_changed_(id, asked_hz);
}

size_t TagScheduler::FirstProbeGroup(uint64_t id) const {
  return static_cast<size_t>(id % std::max<size_t>(probe_groups_.size(), 1));
}

void TagScheduler::StartProbe(uint64_t id, Entry& e, size_t group, const Now& now) {
  if (probe_groups_.empty()) return;
  e.probe_group = static_cast<int>(group % probe_groups_.size());
  e.probe_since_ns = now.mono_ns;
  e.next_choose_ns = now.mono_ns + options_.choose_interval_ns;
  e.view.anchors = probe_groups_[static_cast<size_t>(e.probe_group)];
  SetAsked(id, e, options_.rates.still_hz);
  Reassign(id, now);
}

void TagScheduler::Disable() {
  selector_.reset();
  planner_.reset();
  plan_ = SlotPlan{};
  tags_.clear();
  next_replan_ns_ = INT64_MAX;
}

TagScheduler::Entry& TagScheduler::Get(uint64_t id) {
  auto it = tags_.find(id);
  if (it == tags_.end()) {
    it = tags_.emplace(id, Entry{}).first;
    it->second.backoff = RetryBackoff(options_.retry, id);
  }
  return it->second;
}

const TagScheduler::TagView* TagScheduler::tag(uint64_t id) const {
  const auto it = tags_.find(id);
  return it == tags_.end() ? nullptr : &it->second.view;
}

void TagScheduler::Forget(uint64_t tag) {
  tags_.erase(tag);
  plan_.tags.erase(tag);
}

void TagScheduler::OnRangeReport(uint64_t tag, const v1::RangeReport& report, const Now& now) {
  if (!configured()) return;
  Entry& e = Get(tag);
  if (e.heard_since_ns == INT64_MIN / 2) e.heard_since_ns = now.mono_ns;
  for (const v1::RangeMeasurement& m : report.measurements()) {
    const bool ok = m.status() == v1::RANGE_STATUS_OK || m.status() == v1::RANGE_STATUS_NLOS_SUSPECTED;
    e.answers.push_back({now.mono_ns, static_cast<uint16_t>(m.anchor_id()), ok});
  }
  while (!e.answers.empty() && now.mono_ns - e.answers.front().t_ns > options_.answer_window_ns) e.answers.pop_front();
  // A tag still on its discovery round is placed as soon as its answers allow; one the server
  // cannot place is re-evaluated from its answers (its set, and its rate after unlocated_probe_ns).
  if ((e.view.anchors.empty() || !Fresh(e, now)) && now.mono_ns >= e.next_choose_ns) Evaluate(tag, e, now);
}

bool TagScheduler::Fresh(const Entry& e, const Now& now) const {
  return e.view.located && now.mono_ns - e.estimate_ns <= options_.estimate_timeout_ns;
}

double TagScheduler::AskedRate(const Entry& e, bool fresh, const Now& now) const {
  if (fresh) return e.view.still ? options_.rates.still_hz : options_.rates.moving_hz;
  const int64_t since = std::max({e.estimate_ns, e.heard_since_ns, e.tag_report_ns});
  const bool probing = now.mono_ns - since > options_.estimate_timeout_ns + options_.unlocated_probe_ns;
  return probing || e.view.still ? options_.rates.still_hz : options_.rates.moving_hz;
}

void TagScheduler::OnServerEstimate(uint64_t tag, const PositionEstimate& estimate, const Now& now) {
  if (!configured() || !estimate.valid) return;
  Entry& e = Get(tag);
  // The server's still test (see the header): only over estimates without a gap longer than
  // estimate_timeout_ns (a tag nobody saw for a while may have gone and come back).
  const bool gap = now.mono_ns - e.estimate_ns > options_.estimate_timeout_ns;
  e.view.located = true;
  e.position = estimate.position_m.cast<double>();
  e.sigma_m = HorizontalSigma(estimate.covariance_m2);
  e.estimate_ns = now.mono_ns;
  const bool was_still = Still(e);
  if (gap || (e.position - e.rest_position).head<2>().norm() > options_.still_radius_m + 2 * e.sigma_m) {
    e.rest_position = e.position;
    e.rest_since_ns = now.mono_ns;
    e.server_still = false;
    e.tag_still = false;  // it moved: a STILL flag from before is out of date
  } else if (now.mono_ns - e.rest_since_ns >= options_.still_after_ns) {
    e.server_still = true;
  }
  e.view.still = Still(e);
  // A probing tag is placed by its first estimate at once.
  if (e.probe_group >= 0 || e.view.still != was_still || now.mono_ns >= e.next_choose_ns) Evaluate(tag, e, now);
}

void TagScheduler::OnTagFlags(uint64_t tag, uint32_t filter_status, const Now& now) {
  if (!configured()) return;
  Entry& e = Get(tag);
  const bool was_probing = !Fresh(e, now) && AskedRate(e, false, now) != AskedRate(e, true, now);
  e.tag_report_ns = now.mono_ns;
  e.tag_still = (filter_status & v1::FILTER_STATUS_STILL) != 0;
  const bool still = Still(e);
  if (still == e.view.still && !was_probing) return;
  e.view.still = still;
  Evaluate(tag, e, now);  // the rate changes now, not at the next choice
}

void TagScheduler::OnAck(uint64_t tag, const v1::TagScheduleAck& ack, const Now& now) {
  const auto it = tags_.find(tag);
  if (it == tags_.end()) return;
  Entry& e = it->second;
  if (ack.sequence() != e.view.sequence) return;  // an older one
  switch (ack.result()) {
    case v1::CONFIG_RESULT_APPLIED:
      ++counters_.acks;
      if (e.pending) {
        const int64_t latency = now.mono_ns - e.decided_ns;
        if (latencies_.size() < kLatencyRing) {
          latencies_.push_back(latency);
        } else {
          latencies_[latency_next_] = latency;
          latency_next_ = (latency_next_ + 1) % kLatencyRing;
        }
      }
      e.view.acked_sequence = ack.sequence();
      e.pending = false;
      e.backoff.Stop();
      break;
    case v1::CONFIG_RESULT_STALE:
      // The tag does not run our revision yet (its ConfigAck restarts the send), or it saw a newer
      // sequence from before a gateway restart: a new sequence is sent on the next retry.
      ++counters_.stale;
      e.view.sequence = 0;
      break;
    default:
      ++counters_.invalid;
      spdlog::warn("tag {:#018x} refused TagSchedule {} ({}): {}", tag, ack.sequence(),
                   v1::ConfigResult_Name(ack.result()), ack.error_detail());
      ++e.view.refused;
      e.pending = false;
      e.backoff.Stop();
      break;
  }
}

void TagScheduler::OnConfigApplied(uint64_t tag, uint32_t revision, const Now& now) {
  if (!configured()) return;
  Entry& e = Get(tag);
  const bool changed = e.applied_revision != revision;
  e.applied_revision = revision;
  if (!changed || revision != revision_) return;
  if (!e.view.anchors.empty()) {
    Push(tag, e, now);
  } else if (DiscoveryShared()) {
    StartProbe(tag, e, FirstProbeGroup(tag), now);
  }
}

void TagScheduler::OnSession(uint64_t tag, const Now& now) {
  if (!configured()) return;
  Entry& e = Get(tag);
  e.view.acked_sequence = 0;
  if (!e.view.anchors.empty()) Push(tag, e, now);
}

std::vector<AnchorAnswerStats> TagScheduler::StatsOf(const Entry& e) const {
  std::vector<AnchorAnswerStats> out;
  for (const Answer& a : e.answers) {
    auto it = std::find_if(out.begin(), out.end(), [&](const AnchorAnswerStats& s) { return s.id == a.anchor; });
    if (it == out.end()) {
      out.push_back({a.anchor, 0, 0});
      it = out.end() - 1;
    }
    ++it->polled;
    if (a.ok) ++it->answered;
  }
  return out;
}

void TagScheduler::Evaluate(uint64_t id, Entry& e, const Now& now) {
  e.next_choose_ns = now.mono_ns + options_.choose_interval_ns;
  const double now_s = double(now.mono_ns) * 1e-9;
  const std::vector<AnchorAnswerStats> stats = StatsOf(e);
  const bool fresh = Fresh(e, now);
  if (!fresh && e.probe_group >= 0) {
    const bool answered = std::any_of(stats.begin(), stats.end(), [](const AnchorAnswerStats& a) { return a.answered > 0; });
    if (!answered) {
      // Nobody in this probe group hears it: the next group, once this one had its dwell.
      if (now.mono_ns - e.probe_since_ns >= options_.probe_dwell_ns)
        StartProbe(id, e, static_cast<size_t>(e.probe_group) + 1, now);
      return;
    }
  }
  AnchorSetChoice choice;
  if (fresh) {
    choice = selector_->Choose(e.position, e.sigma_m, stats, &e.set_state, now_s);
  } else if (e.view.anchors.empty() || e.probe_group >= 0) {
    choice = selector_->ChooseDiscovery(stats, &e.set_state, now_s);
  } else {
    choice.anchors = e.view.anchors;  // no fresh estimate: keep the last set
  }
  if (choice.anchors.empty()) return;  // nothing heard yet: stays on the discovery round
  if (e.probe_group >= 0) {
    e.probe_group = -1;  // answered: its own set from now on
    e.view.anchors.clear();  // so the new set counts as the first, not as a change
  }
  const double asked = AskedRate(e, fresh, now);
  const bool set_changed = choice.anchors != e.view.anchors;
  const bool rate_changed = asked != e.view.asked_hz;
  // The plan proved the tag's cells for its planned position +- (3 sigma + motion margin): moving
  // or growing less sure by half the margin re-plans it (SlotPlanner::Reassign re-checks only it).
  const bool moved = fresh && e.view.slot &&
                     ((e.position - e.planned_position).head<2>().norm() + 3 * std::max(0.0, e.sigma_m - e.planned_sigma_m) >
                      0.5 * options_.motion_margin_m);
  if (!set_changed && !rate_changed && !moved && e.view.slot) return;
  if (set_changed) {
    if (!e.view.anchors.empty()) ++e.view.set_changes;
    e.view.anchors = choice.anchors;
  }
  if (rate_changed) SetAsked(id, e, asked);
  e.planned_position = e.position;
  e.planned_sigma_m = e.sigma_m;
  Reassign(id, now);
}

TagDemand TagScheduler::DemandOf(uint64_t id, const Entry& e) const {
  TagDemand d;
  d.device_id = id;
  d.asked_hz = e.view.asked_hz > 0 ? e.view.asked_hz : options_.rates.moving_hz;
  d.floor_hz = std::min(options_.rates.floor_hz, d.asked_hz);
  d.located = e.view.located;
  d.position = e.planned_position;
  d.sigma_m = e.planned_sigma_m;
  d.anchors = e.view.anchors;
  return d;
}

std::vector<TagDemand> TagScheduler::Demands() const {
  std::vector<TagDemand> out;
  out.reserve(tags_.size());
  for (const auto& [id, e] : tags_)
    if (!e.view.anchors.empty()) out.push_back(DemandOf(id, e));
  return out;
}

void TagScheduler::Reassign(uint64_t id, const Now& now) {
  const std::vector<TagDemand> demands = Demands();
  const std::vector<uint64_t> changed = planner_->Reassign(demands, id, &plan_);
  std::unordered_set<uint64_t> push(changed.begin(), changed.end());
  push.insert(id);  // its set or rate changed even when its slot did not
  for (uint64_t t : push) {
    const auto it = tags_.find(t);
    if (it == tags_.end()) continue;
    const auto p = plan_.tags.find(t);
    if (p == plan_.tags.end()) continue;
    it->second.view.slot = p->second;
    Push(t, it->second, now);
  }
}

void TagScheduler::Replan(const Now& now) {
  ++counters_.replans;
  const std::vector<TagDemand> demands = Demands();
  plan_ = planner_->Plan(demands, &plan_);
  for (auto& [id, e] : tags_) {
    const auto p = plan_.tags.find(id);
    if (p == plan_.tags.end()) continue;
    if (e.view.slot && *e.view.slot == p->second) continue;
    e.view.slot = p->second;
    Push(id, e, now);
  }
}

uint32_t TagScheduler::NextSequence(const Now& now) {
  const int64_t base = std::max<int64_t>(1, (now.wall_ns / 1'000'000'000 - kSequenceEpochS) * 8);
  last_sequence_ = static_cast<uint32_t>(std::max<int64_t>(int64_t(last_sequence_) + 1, base));
  return last_sequence_;
}

void TagScheduler::Push(uint64_t id, Entry& e, const Now& now) {
  if (!e.view.slot || e.view.anchors.empty()) return;
  e.view.sequence = NextSequence(now);
  if (!e.pending) e.decided_ns = now.mono_ns;  // a change while one is pending: the older decision counts
  e.pending = true;
  e.backoff.Start(now.mono_ns);
  // A tag that does not run this revision yet would answer STALE: it is sent once its ConfigAck
  // or Heartbeat says it does (OnConfigApplied); until then the backoff only waits.
  if (e.applied_revision == revision_) Transmit(id, e);
}

void TagScheduler::Transmit(uint64_t id, Entry& e) {
  msg_.Clear();
  msg_.set_config_revision(revision_);
  msg_.set_sequence(e.view.sequence);
  v1::RangingSchedule* s = msg_.mutable_schedule();
  s->set_method(frame_.method);
  s->set_superframe_period_us(frame_.superframe_period_us);
  s->set_slot_index(frame_.reserved_slots + e.view.slot->slot_index);
  s->set_slot_count(frame_.slot_count);
  s->set_slot_length_us(frame_.slot_length_us);
  s->set_report_rate_hz(frame_.report_rate_hz);
  s->set_frame_divider(e.view.slot->frame_divider);
  s->set_frame_offset(e.view.slot->frame_offset);
  for (uint16_t a : e.view.anchors) {
    const auto it = anchors_.find(a);
    if (it != anchors_.end()) *msg_.add_anchors() = it->second;
  }
  ++counters_.schedules_sent;
  send_(id, msg_);
}

void TagScheduler::Tick(const Now& now) {
  if (!configured()) return;
  if (now.mono_ns >= next_replan_ns_) {
    next_replan_ns_ = now.mono_ns + options_.replan_interval_ns;
    Replan(now);
  }
  const bool shared = DiscoveryShared();
  for (auto& [id, e] : tags_) {
    // Tags left on a discovery slot that became shared are probed too.
    if (shared && e.view.anchors.empty() && e.applied_revision == revision_ && e.probe_group < 0)
      StartProbe(id, e, FirstProbeGroup(id), now);
    // A probing tag whose round brings no report still moves on to the next group.
    if (e.probe_group >= 0 && now.mono_ns - e.probe_since_ns >= options_.probe_dwell_ns &&
        now.mono_ns >= e.next_choose_ns)
      Evaluate(id, e, now);
    if (!e.pending || !e.backoff.due(now.mono_ns)) continue;
    if (e.view.sequence == 0) e.view.sequence = NextSequence(now);  // after a STALE
    e.backoff.Retried(now.mono_ns);
    if (e.applied_revision != revision_) continue;
    ++counters_.retransmissions;
    Transmit(id, e);
  }
}

int64_t TagScheduler::next_due_ns() const {
  int64_t due = configured() ? next_replan_ns_ : INT64_MAX;
  for (const auto& [id, e] : tags_) {
    if (e.pending) due = std::min(due, e.backoff.next_ns());
    if (e.probe_group >= 0) due = std::min(due, std::max(e.probe_since_ns + options_.probe_dwell_ns, e.next_choose_ns));
  }
  return due;
}

}  // namespace uwb
