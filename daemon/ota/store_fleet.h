// The approved boards as the store has them (devices + the anchors' survey sites), for the rollout
// engine's RolloutEngineDeps::fleet. The firmware version is the store's (last Hello); the engine
// overrides it with newer Hellos it saw. last_seen_ms is the store's (written by the gateway's
// history batches, so at most a second or two behind).
// Thread-safety: as Store (its thread).
#pragma once

#include <vector>

#include "core/common/status.h"
#include "daemon/ota/board_ota_control.h"

namespace uwb {

class Store;

Result<std::vector<FleetBoard>> FleetFromStore(Store& store);

}  // namespace uwb
