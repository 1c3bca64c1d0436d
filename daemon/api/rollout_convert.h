// Rollout records (daemon/store/rollout_records.h) <-> uwb.v1.api messages (rollouts.proto), and the
// hub's "rollout" events. Thread-safety: reentrant.
#pragma once

#include "daemon/hub/position_hub.h"
#include "daemon/store/rollout_records.h"
#include "uwb/v1/rollouts.pb.h"

namespace uwb {

// `with_boards`: fill Rollout.boards (GetRollout); the wave progress is always filled.
void RolloutToProto(const StoredRollout& r, bool with_boards, v1::api::Rollout* out);
void RolloutEventToProto(const RolloutEventRecord& e, v1::api::RolloutEvent* out);
// The hub's topic of rollout events; the JSON is RolloutEvent's JSON mapping.
inline constexpr const char* kRolloutTopic = "rollout";
// Publishes `e` on the hub (RolloutEngineDeps::on_event of the daemon).
void PublishRolloutEvent(PositionHub& hub, const RolloutEventRecord& e);

}  // namespace uwb
