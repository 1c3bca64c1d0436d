// Rollout records (issue 14): one firmware rollout, its boards and its events, as the rollout engine
// (daemon/ota/rollout_engine.h) keeps them in memory and the store keeps them in SQLite (tables
// rollouts, rollout_boards, rollout_events; migrations 7 and 10, store_rollouts.cpp).
//
// Times: *_ms are wall-clock ms since the Unix epoch (shown, stored). Timers of the engine are not
// stored: they restart when uwbd restarts.
// Thread-safety: plain values.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace uwb {

// pending: made, not started; running; paused (operator: no new offers or applies); halted (a wave's
// failure ratio was exceeded: stopped by itself); aborted (operator); completed (every wave healthy).
enum class RolloutState : uint8_t { kPending, kRunning, kPaused, kHalted, kAborted, kCompleted };
// queued -> offered (OtaOffer sent) -> downloading -> ready (verified) -> applying (OTA_APPLY sent)
// -> trial (booted the new image) -> succeeded (health check passed, OtaStatus APPLIED).
// failed(reason): download/verify/apply refused or a timeout; rolled_back(reason): the trial image
// failed or was aborted; skipped: already on the version.
enum class BoardOtaState : uint8_t {
  kQueued, kOffered, kDownloading, kReady, kApplying, kTrial, kSucceeded, kFailed, kRolledBack, kSkipped
};

// Lower-case names as stored and shown: "pending", ..., "rolled_back". Never null.
const char* RolloutStateName(RolloutState s);
const char* BoardOtaStateName(BoardOtaState s);
std::optional<RolloutState> ParseRolloutState(const std::string& name);
std::optional<BoardOtaState> ParseBoardOtaState(const std::string& name);
// A rollout that changes nothing any more (halted, aborted, completed).
bool RolloutFinished(RolloutState s);
// A board whose outcome is known (succeeded, failed, rolled_back, skipped).
bool BoardOtaFinished(BoardOtaState s);

enum class RolloutTargetKind : uint8_t { kRole, kHardwareRevision, kBoards };
const char* RolloutTargetKindName(RolloutTargetKind k);  // "role", "hardware_revision", "boards"
std::optional<RolloutTargetKind> ParseRolloutTargetKind(const std::string& name);

struct RolloutTarget {
  RolloutTargetKind kind = RolloutTargetKind::kRole;
  std::string value;                // role "tag"/"anchor", or the hardware revision
  std::vector<uint64_t> boards;     // kBoards: the device ids
};

// One wave's size: `count` boards, or `percent` of all the rollout's boards (cumulative: "10%"
// means up to 10 % of the boards have been in a wave by the end of this one). Exactly one is set.
struct WaveSize {
  uint32_t count = 0;
  double percent = 0;
};

// "1,10%,100%" <-> waves. Parse: kInvalidArgument naming the item ("waves[1] \"0%\": ...") for an
// empty list, a count of 0, a percent outside (0, 100] or percents that do not grow.
std::string WavesText(const std::vector<WaveSize>& waves);
Result<std::vector<WaveSize>> ParseWaves(const std::string& text);

struct RolloutRecord {
  uint32_t id = 0;                  // 1.., given by the store
  uint32_t image_id = 0;
  std::string image_version;        // "MAJOR.MINOR.PATCH" of the image
  RolloutTarget target;
  std::vector<WaveSize> waves;      // as asked
  double max_failure_ratio = 0;     // failed / boards of a wave above this halts the rollout
  uint32_t max_anchors_down = 1;    // per site, anchors applying or on trial at once
  int64_t download_timeout_ms = 0;  // offer -> ready
  int64_t apply_timeout_ms = 0;     // apply -> confirmed (health check)
  uint32_t apply_delay_ms = 0;      // OTA_APPLY's reboot delay
  int64_t apply_not_before_ms = 0;  // the boards reboot into the image at this wall-clock time, 0: when ready
  RolloutState state = RolloutState::kPending;
  uint32_t current_wave = 0;        // 0-based index of the wave running (or the last one)
  uint32_t wave_count = 0;          // waves after resolution (empty waves dropped)
  std::string reason;               // why halted / aborted, or "" 
  std::string created_by;
  int64_t created_at_ms = 0;
  int64_t updated_at_ms = 0;
};

struct RolloutBoardRecord {
  uint64_t device_id = 0;
  uint32_t wave = 0;                // 0-based
  bool anchor = false;
  int64_t site_id = 0;              // the anchor's site, 0: none
  BoardOtaState state = BoardOtaState::kQueued;
  std::string reason;               // failed / rolled_back: why; else ""
  std::string from_version;         // the version it ran when the rollout started
  uint32_t bytes_received = 0;      // the last OtaStatus' (stored at state changes only)
  int64_t updated_at_ms = 0;
};

// One state change. device_id 0: of the rollout (state is a RolloutState name), else of that board
// (a BoardOtaState name).
struct RolloutEventRecord {
  int64_t seq = 0;                  // given by the store, increasing
  uint32_t rollout_id = 0;
  uint64_t device_id = 0;
  int64_t at_ms = 0;
  std::string state;
  std::string detail;
};

struct StoredRollout {
  RolloutRecord rollout;
  std::vector<RolloutBoardRecord> boards;  // ordered by wave, then device id
};

}  // namespace uwb
