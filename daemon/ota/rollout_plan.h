// Rollout planning (issue 14): what a rollout request asks, checked, and the boards it resolves to,
// split into waves. Pure functions; the engine (rollout_engine.h) calls them when a rollout is made.
// Thread-safety: none needed (no state).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "daemon/ota/board_ota_control.h"
#include "daemon/store/rollout_records.h"

namespace uwb {

struct RolloutRequest {
  uint32_t image_id = 0;                   // the repository's image, 1..
  RolloutTarget target;                    // role "tag"/"anchor", a hardware revision, or board ids
  std::string waves = "1,10%,100%";        // see ParseWaves (rollout_records.h); the last takes the rest
  double max_failure_ratio = 0.1;          // 0..1: a wave with failed / boards above it halts
  uint32_t max_anchors_down = 1;           // per site, >= 1
  int64_t download_timeout_ms = 15 * 60 * 1000;  // offer -> verified image, > 0
  int64_t apply_timeout_ms = 5 * 60 * 1000;      // OTA_APPLY -> health check passed, > 0
  uint32_t apply_delay_ms = 0;             // OTA_APPLY's reboot delay
  // Wall-clock ms since the Unix epoch: the boards reboot into the image at this time (not before;
  // later if they are ready later, or the anchors' K limit holds them); 0: as soon as ready.
  // Excludes apply_delay_ms.
  int64_t apply_not_before_ms = 0;
  bool start = true;                       // false: stays pending until resumed
  std::string who = "api";
};

struct RolloutPlan {
  RolloutRecord rollout;                   // id 0, state pending or running, created/updated unset
  std::vector<RolloutBoardRecord> boards;  // by wave, then device id; already on the version: skipped
  std::string note;                        // e.g. "2 boards of another hardware revision left out"
};

// Checks `request` (kInvalidArgument naming the field) and resolves its target against `fleet`:
// kNotFound for a listed board that is not approved, kInvalidArgument for a listed board of another
// hardware revision than the image's, kFailedPrecondition when no board matches. Boards of a role or
// revision target whose hardware does not fit the image are left out (counted in `note`). Boards
// already running image.version are skipped (in wave 0) and are not counted in the waves' sizes.
Result<RolloutPlan> PlanRollout(const RolloutRequest& request, const ImageInfo& image,
                                const std::vector<FleetBoard>& fleet);

// The number of boards that are in waves 0..i once wave i has started, for `n` boards to update; the
// last wave always reaches n. Waves that would add nothing are dropped, so the result is strictly
// increasing and ends at n (empty when n == 0).
std::vector<uint32_t> WaveEnds(const std::vector<WaveSize>& waves, uint32_t n);

}  // namespace uwb
