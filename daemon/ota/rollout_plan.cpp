#include "daemon/ota/rollout_plan.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "daemon/store/rollout_records.h"

namespace uwb {
namespace {

std::string Hex(uint64_t id) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(id));
  return buf;
}

Status Invalid(std::string m) { return Status(StatusCode::kInvalidArgument, std::move(m)); }

}  // namespace

std::vector<uint32_t> WaveEnds(const std::vector<WaveSize>& waves, uint32_t n) {
  std::vector<uint32_t> ends;
  uint32_t prev = 0;
  for (const WaveSize& w : waves) {
    uint32_t end = w.count > 0 ? prev + w.count
                               : static_cast<uint32_t>(std::ceil(w.percent / 100.0 * static_cast<double>(n) - 1e-9));
    end = std::min(end, n);
    if (end <= prev) continue;
    ends.push_back(end);
    prev = end;
  }
  if (prev < n) {
    if (ends.empty()) ends.push_back(n);
    else ends.back() = n;
  }
  return ends;
}

Result<RolloutPlan> PlanRollout(const RolloutRequest& q, const ImageInfo& image, const std::vector<FleetBoard>& fleet) {
  if (q.image_id == 0) return Invalid("image_id: required (1..)");
  if (!std::isfinite(q.max_failure_ratio) || q.max_failure_ratio < 0 || q.max_failure_ratio > 1) {
    return Invalid("max_failure_ratio: " + std::to_string(q.max_failure_ratio) + " is outside 0..1");
  }
  if (q.max_anchors_down < 1) return Invalid("max_anchors_down: at least 1 (anchors rebooting at once per site)");
  if (q.download_timeout_ms <= 0) return Invalid("download_timeout_ms: must be > 0");
  if (q.apply_timeout_ms <= 0) return Invalid("apply_timeout_ms: must be > 0");
  if (q.apply_not_before_ms < 0) return Invalid("apply_not_before_ms: must be >= 0 (ms since the Unix epoch; 0: when ready)");
  if (q.apply_not_before_ms != 0 && q.apply_delay_ms != 0) {
    return Invalid("apply_not_before_ms: set it or apply_delay_ms, not both");
  }
  Result<std::vector<WaveSize>> waves = ParseWaves(q.waves);
  if (!waves.ok()) return waves.status();

  std::vector<const FleetBoard*> chosen;
  size_t other_hardware = 0;
  const auto fits = [&](const FleetBoard& b) {
    return image.hardware_revision.empty() || b.hardware_revision == image.hardware_revision;
  };
  switch (q.target.kind) {
    case RolloutTargetKind::kRole:
      if (q.target.value != "tag" && q.target.value != "anchor") {
        return Invalid("target.role: \"" + q.target.value + "\" is not tag or anchor");
      }
      [[fallthrough]];
    case RolloutTargetKind::kHardwareRevision: {
      if (q.target.value.empty()) return Invalid("target: the role or hardware revision is empty");
      for (const FleetBoard& b : fleet) {
        const bool match = q.target.kind == RolloutTargetKind::kRole ? b.role == q.target.value
                                                                      : b.hardware_revision == q.target.value;
        if (!match) continue;
        if (!fits(b)) {
          ++other_hardware;
          continue;
        }
        chosen.push_back(&b);
      }
      break;
    }
    case RolloutTargetKind::kBoards: {
      if (q.target.boards.empty()) return Invalid("target.boards: no board listed");
      std::map<uint64_t, const FleetBoard*> by_id;
      for (const FleetBoard& b : fleet) by_id[b.device_id] = &b;
      std::set<uint64_t> seen;
      for (uint64_t id : q.target.boards) {
        if (!seen.insert(id).second) return Invalid("target.boards: " + Hex(id) + " is listed twice");
        auto it = by_id.find(id);
        if (it == by_id.end()) return Status(StatusCode::kNotFound, "target.boards: " + Hex(id) + " is not an approved board");
        if (!fits(*it->second)) {
          return Invalid("target.boards: " + Hex(id) + " is hardware revision \"" + it->second->hardware_revision +
                         "\", image " + std::to_string(image.image_id) + " is for \"" + image.hardware_revision + "\"");
        }
        chosen.push_back(it->second);
      }
      break;
    }
  }
  if (chosen.empty()) {
    return Status(StatusCode::kFailedPrecondition,
                  std::string("target ") + RolloutTargetKindName(q.target.kind) + ": no approved board matches" +
                      (other_hardware > 0 ? " (" + std::to_string(other_hardware) + " of another hardware revision)" : ""));
  }
  std::sort(chosen.begin(), chosen.end(), [](const FleetBoard* a, const FleetBoard* b) { return a->device_id < b->device_id; });

  RolloutPlan plan;
  RolloutRecord& r = plan.rollout;
  r.image_id = q.image_id;
  r.image_version = image.version;
  r.target = q.target;
  r.waves = *waves;
  r.max_failure_ratio = q.max_failure_ratio;
  r.max_anchors_down = q.max_anchors_down;
  r.download_timeout_ms = q.download_timeout_ms;
  r.apply_timeout_ms = q.apply_timeout_ms;
  r.apply_delay_ms = q.apply_delay_ms;
  r.apply_not_before_ms = q.apply_not_before_ms;
  r.state = q.start ? RolloutState::kRunning : RolloutState::kPending;
  r.created_by = q.who;

  std::vector<const FleetBoard*> update;
  for (const FleetBoard* b : chosen) {
    RolloutBoardRecord rb;
    rb.device_id = b->device_id;
    rb.anchor = b->role == "anchor";
    rb.site_id = b->site_id;
    rb.from_version = b->firmware_version;
    if (b->firmware_version == image.version) {
      rb.state = BoardOtaState::kSkipped;
      rb.reason = "already on " + image.version;
      plan.boards.push_back(rb);
    } else {
      update.push_back(b);
    }
  }
  const std::vector<uint32_t> ends = WaveEnds(r.waves, static_cast<uint32_t>(update.size()));
  r.wave_count = std::max<uint32_t>(1, static_cast<uint32_t>(ends.size()));
  uint32_t wave = 0;
  for (uint32_t i = 0; i < update.size(); ++i) {
    while (wave < ends.size() && i >= ends[wave]) ++wave;
    RolloutBoardRecord rb;
    rb.device_id = update[i]->device_id;
    rb.wave = wave;
    rb.anchor = update[i]->role == "anchor";
    rb.site_id = update[i]->site_id;
    rb.from_version = update[i]->firmware_version;
    plan.boards.push_back(rb);
  }
  std::stable_sort(plan.boards.begin(), plan.boards.end(), [](const RolloutBoardRecord& a, const RolloutBoardRecord& b) {
    return a.wave != b.wave ? a.wave < b.wave : a.device_id < b.device_id;
  });
  if (other_hardware > 0) {
    plan.note = std::to_string(other_hardware) + " board(s) of another hardware revision left out";
  }
  return plan;
}

}  // namespace uwb
