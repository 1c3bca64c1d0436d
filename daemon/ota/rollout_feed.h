// The daemon's one call per authenticated uplink of an approved board (issue 14): feeds what the
// rollout engine needs (Hello -> OnBoardOnline with its firmware version, OtaStatus -> OnOtaStatus)
// and ignores the rest. Returns whether the message was one of those.
// Thread-safety: as RolloutEngine (the store thread).
#pragma once

#include <cstdint>

#include "daemon/ota/rollout_engine.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

bool FeedRolloutEngine(RolloutEngine& engine, uint64_t device_id, const v1::UplinkMessage& uplink);

}  // namespace uwb
