// RolloutEngine (issue 14; docs/api.md "Rollouts"): staged firmware rollouts to the boards, durable
// in the store, that stop themselves.
//
// A rollout is an image, a target resolved to boards when it is made (rollout_plan.h), and waves.
// Wave i+1 starts only when every board of wave i is finished (succeeded, failed, rolled back,
// skipped) and the wave is healthy: failed + rolled back <= max_failure_ratio x the wave's boards
// (skipped ones not counted). As soon as a wave's failures exceed that, the rollout is halted by
// itself: no new offers or applies; downloads still going are aborted (OTA_ABORT) and their boards go
// back to queued; boards applying or on trial finish their health check and are recorded.
// Per board: queued -> offered (OtaOffer) -> downloading -> ready -> applying (OTA_APPLY) -> trial
// -> succeeded; or failed(reason) / rolled_back(reason) / skipped (already on the version).
// All boards of the running wave are offered at once (the chunk server paces the transfer). A
// ready tag is applied at once; a ready anchor only while fewer than max_anchors_down anchors of
// its site are down, so positioning continues. Down: applying or on trial in any rollout, or
// silent for any reason: an approved anchor of the site (in a rollout or not) the gateway has not
// heard for anchor_silent_ms (or never), as the fleet says (refreshed at Open and every Tick; a
// board's own OtaStatus or Hello marks it heard at once).
// Apply time: with apply_not_before_ms set, ready boards wait (READY, "waits for the apply time")
// and are applied from kApplyLeadMs before it with the time left as OTA_APPLY's delay, so they
// reboot at that time (the K limit still holds: anchors beyond it go later). The apply timeout
// counts from the reboot. A halt cancels (OTA_ABORT, back to queued) the applies whose reboot is
// still ahead; a pause does not (they were sent at most kApplyLeadMs before the time).
// Pause: no new offers or applies: queued boards stay queued, boards downloading finish their
// download and wait ready (an anchor or tag already applying or on trial finishes its health
// check). Resume: continues (also starts a pending rollout): the ready boards are applied, the
// queued offered. Abort: OTA_ABORT to every board not yet confirmed; boards downloading or ready
// are failed("aborted ... before the apply") (the board drops its download and keeps running its
// version), boards applying or on trial stay until they report (rolled_back, or succeeded if they
// had already confirmed), and the rollout is aborted. An abort lost while the board rebooted into
// its trial is sent again when the board says it is on trial (Hello with the new version, TRIAL).
// Timeouts (per rollout): download_timeout_ms from the offer to ready, apply_timeout_ms from the
// apply to the board's confirmation; past them the board gets OTA_ABORT and is failed(timeout).
// Timers are monotonic (Clock::now().mono_ns) and restart when the engine is reopened.
// Lost datagrams: a board still OFFERED (no DOWNLOADING report) is offered again, and one still
// APPLYING (no trial boot) is sent OTA_APPLY again (with the reboot delay left to the apply time),
// every kResendNs from Tick(); a board that has the offer resumes, one that has applied refuses the repeat (busy, or not READY).
//
// Durability: every change (rollout and boards) and its event are committed to the store
// (synchronous=FULL) before the commands it leads to are sent, so a kill -9 at any point leaves a
// store the engine can continue from: Open() reloads every rollout; a board that was offered or
// downloading is offered again (the board resumes the same image id), a board that was applying is
// sent OTA_APPLY again when it reports READY. A store write that fails is logged (error) and the
// engine goes on with its state in memory.
// Events: every change is one RolloutEventRecord: logged (spdlog, info; failures warn), stored
// (rollout_events) and passed to `on_event` (the daemon publishes it on the hub).
//
// Board input: the daemon feeds OnOtaStatus for every OtaStatus and OnBoardOnline for every Hello,
// and calls Tick() periodically (every second is plenty) for the timeouts.
// Thread-safety: none. Every method must be called from the thread that owns the Store (uwbd's
// store thread); BoardOtaControl and on_event are called from it too.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "daemon/core/clock.h"
#include "daemon/ota/board_ota_control.h"
#include "daemon/ota/rollout_plan.h"
#include "daemon/store/rollout_records.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

class Store;

struct RolloutEngineDeps {
  Store* store = nullptr;                 // required, outlives the engine
  BoardOtaControl* control = nullptr;     // required
  const Clock* clock = nullptr;           // required
  // The approved boards now (registry + survey). Required.
  std::function<Result<std::vector<FleetBoard>>()> fleet;
  // The repository's image, nullopt when there is none. Required.
  std::function<std::optional<ImageInfo>(uint32_t image_id)> image;
  // Optional: every event after it is stored (the hub).
  std::function<void(const RolloutEventRecord&)> on_event;
  // An anchor not heard for longer than this (FleetBoard::last_seen_ms) is down (see the top). The
  // boards' heartbeat is every second.
  int64_t anchor_silent_ms = 10'000;
};

struct WaveProgress {
  uint32_t wave = 0;
  uint32_t boards = 0, queued = 0, in_progress = 0, succeeded = 0, failed = 0, skipped = 0;
  bool started = false, finished = false;
};

// Per-wave counts of a rollout (failed includes rolled back).
std::vector<WaveProgress> WavesOf(const StoredRollout& r);

// Apply time (RolloutRecord::apply_not_before_ms, T): ready boards wait until T - kApplyLeadMs,
// then get OTA_APPLY with duration_ms = T - now (0 once T has passed), so every board applied
// ahead reboots at T by its own clock. Not earlier than that: OTA_APPLY already marks the image
// for a trial boot, so a board that resets for any reason between the apply and T boots it early.
inline constexpr int64_t kApplyLeadMs = 10'000;
// Whether ready boards may be applied now (no apply time, or T - now <= kApplyLeadMs).
bool ApplyTimeNear(const RolloutRecord& r, int64_t now_wall_ms);
// OTA_APPLY's duration_ms now: apply_delay_ms without an apply time, else T - now clamped to
// 0..kApplyLeadMs.
uint32_t ApplyDelayMs(const RolloutRecord& r, int64_t now_wall_ms);

class RolloutEngine {
 public:
  static constexpr int64_t kResendNs = 5'000'000'000;
  // Loads every rollout of the store and continues the unfinished ones (see Durability).
  static Result<std::unique_ptr<RolloutEngine>> Open(RolloutEngineDeps deps);

  // Plans (rollout_plan.h), stores and starts a rollout. kNotFound for an unknown image, the plan's
  // errors, kFailedPrecondition naming a board that another rollout may still touch (offered ..
  // trial, or queued in a rollout not halted, aborted or completed).
  Result<StoredRollout> Create(const RolloutRequest& request);
  Result<StoredRollout> Get(uint32_t id) const;  // kNotFound
  std::vector<StoredRollout> List() const;       // oldest first
  // kNotFound; kFailedPrecondition when the state does not allow it (e.g. resume of an aborted one).
  Result<StoredRollout> Pause(uint32_t id, const std::string& who);
  Result<StoredRollout> Resume(uint32_t id, const std::string& who);
  Result<StoredRollout> Abort(uint32_t id, const std::string& who);

  // A rollout not finished, or one of whose boards still downloads, uses the image (the
  // repository refuses to delete it).
  bool ImageInUse(uint32_t image_id) const;

  void OnOtaStatus(uint64_t device_id, const v1::OtaStatus& status);
  // A Hello (the board's session is up) with the version it runs.
  void OnBoardOnline(uint64_t device_id, const std::string& firmware_version);
  void Tick();

 private:
  struct Timers {
    int64_t offered_ns = 0, applied_ns = 0;
    int64_t resent_ns = 0;       // the offer or OTA_APPLY last sent again (kResendNs)
    int64_t apply_delay_ns = 0;  // the reboot delay of the OTA_APPLY sent
    bool apply_sent = false;     // by this engine instance
  };
  struct Live {
    StoredRollout s;
    std::vector<Timers> timers;  // per board
  };
  // Changes of one rollout collected during one call, committed together, then commands sent.
  struct Batch {
    bool rollout_changed = false;
    std::vector<size_t> boards;
    std::vector<RolloutEventRecord> events;
    std::vector<std::function<void()>> commands;
  };

  explicit RolloutEngine(RolloutEngineDeps deps) : d_(std::move(deps)) {}
  Now now() const { return d_.clock->now(); }
  void SetBoard(Live& l, size_t i, BoardOtaState s, std::string reason, Batch& b);
  void SetRollout(Live& l, RolloutState s, std::string reason, Batch& b);
  void Commit(Live& l, Batch& b);
  void Advance(Live& l, Batch& b);
  void Halt(Live& l, std::string reason, Batch& b);
  // OTA_APPLY to board i, with the reboot delay of the rollout's apply time (ApplyDelayMs).
  void SendApply(Live& l, size_t i, Batch& b);
  // An aborted rollout's board that says it is on trial: OTA_ABORT once more.
  void AbortAgain(Live& l, size_t i, Batch& b);
  bool CanApply(const Live& l, size_t i) const;
  void Offer(Live& l, size_t i, Batch& b);
  void CheckTimeouts(Live& l, Batch& b);
  // The rollout and board index an OtaStatus / Hello of `device_id` is about: the newest rollout in
  // which the board is offered..trial; nullopt when none.
  std::optional<std::pair<Live*, size_t>> Find(uint64_t device_id);
  // Reloads silent_anchors_ from the fleet (only while a rollout is unfinished).
  void RefreshSilentAnchors();
  // The board was heard just now: true if it was a silent anchor (no longer).
  bool Heard(uint64_t device_id);
  void AdvanceAll();

  RolloutEngineDeps d_;
  std::map<uint32_t, Live> rollouts_;
  std::map<uint64_t, std::string> versions_;  // the version of each board's last Hello
  std::map<uint64_t, int64_t> silent_anchors_;  // approved anchors not heard lately -> their site
};

}  // namespace uwb
