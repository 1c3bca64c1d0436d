// Store: the gateway daemon's persistent state in one SQLite file.
//
// What it holds: sites and floor plans, anchors with their survey and an audit history of every
// change, devices (enrollment, keys, roles, short addresses, config acks), config revisions,
// settings, calibration runs (the newest 50), and the position history of every tag.
//
// Opening: Store::Open(path) creates the file if absent and migrates it to kSchemaVersion (schema.h).
// A file that is not a database or is corrupt gives kDataLoss and is left untouched; a file written
// by a newer schema gives kFailedPrecondition and is left untouched. Connection settings: WAL
// journal, foreign keys ON, busy timeout (StoreOptions::busy_timeout_ms), prepared-statement cache.
// An advisory lock file "<path>.lock" keeps a second Store (any process) from opening the same
// database for writing: the second Open gives kUnavailable.
//
// Durability (see also docs/operations.md, "Durability"):
//  * Every call that changes sites, anchors, devices (except TouchDevice), config revisions, calibration runs or
//    settings commits its own transaction with synchronous=FULL before returning OK: once it
//    returns, the change survives kill -9 and power loss.
//  * AppendPositions and TouchDevice only buffer in memory. The buffer is written in one transaction
//    with synchronous=NORMAL when it reaches StoreOptions::position_batch_size samples, when the
//    caller calls FlushPositions() (from its timer), before a position query, and on destruction.
//    kill -9 loses at most the samples and last-seen updates appended since the last flush, i.e. the
//    last batch. A power loss or OS crash may also lose batches flushed since the last FULL commit or
//    WAL checkpoint (NORMAL does not fsync the WAL at commit).
//
// Errors: every call returns Status / Result<T> (core/common/status.h); none throws. Messages are
// owned strings that name the field and the value at fault, e.g.
//   invalid_argument: anchor id "A-very-long-id..." is 40 characters, at most 32 allowed
// Codes:
//   kNotFound            no such anchor/device/site/revision/setting
//   kAlreadyExists       duplicate anchor id, site name, short address, device already at an anchor
//   kInvalidArgument     malformed input (id too long, non-finite coordinate, bad JSON, ...)
//   kFailedPrecondition  expected version mismatch, wrong device state, database newer than the code
//   kDataLoss            the database file is corrupt or not a database
//   kUnavailable         database locked by another process/writer
//   kResourceExhausted   disk full
//   kInternal            any other SQLite failure
//
// Thread-safety: NOT thread-safe. The daemon owns one Store and calls it from a single store thread
// or strand. The object may be moved between threads between calls.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/common/status.h"
#include "daemon/store/rollout_records.h"
#include "daemon/store/store_types.h"

namespace uwb {

class Database;

struct StoreOptions {
  // How long a statement waits for a lock held by another connection (e.g. a reader) before
  // failing with kUnavailable.
  int busy_timeout_ms = 5000;
  // Buffered position samples that trigger an automatic flush inside AppendPositions.
  size_t position_batch_size = 512;
  // Create the database file if it does not exist (otherwise Open gives kNotFound).
  bool create_if_missing = true;
  // Take the "<path>.lock" advisory lock (single writer). Only tests of the locking turn it off.
  bool lock_file = true;
  // Wall clock for created/updated/audit times, ms since the Unix epoch. Default: system clock.
  std::function<int64_t()> now_ms;
};

// The store's file name in uwbd's state directory.
inline constexpr const char* kStoreFileName = "uwbd.db";

class Store {
 public:
  static Result<std::unique_ptr<Store>> Open(const std::string& path,
                                                  StoreOptions options = {});
  // How many boards the database at `path` lists as approved: 0 for a missing file or one without
  // a schema yet. Reads through a read-only connection (immutable when there is no WAL, so no
  // -wal/-shm file is created) and takes no lock, so it can run before Open (uwbd's gateway-key
  // check at start-up). kDataLoss / kUnavailable as for Open.
  static Result<int64_t> CountApprovedDevices(const std::string& path);
  // Flushes buffered positions and last-seen updates (errors are dropped; call FlushPositions()
  // first to see them), closes the database and releases the lock.
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const std::string& path() const { return path_; }
  // PRAGMA user_version of the open file (kSchemaVersion after Open), -1 if it cannot be read.
  int schema_version() const;

  // ---- anchors (durable) ----
  // kAlreadyExists for a duplicate id or a device already at another anchor; kInvalidArgument for
  // a bad id or non-finite coordinate; kNotFound for an unknown site_id.
  Result<AnchorRecord> AddAnchor(const AnchorFields& fields, const std::string& who);
  // Applies `patch`; with `expected_version` set, fails with kFailedPrecondition unless the anchor is
  // at that version (optimistic concurrency for editors). A patch that changes nothing returns the
  // record unchanged (no version bump, no history row).
  Result<AnchorRecord> UpdateAnchor(const std::string& id, const AnchorPatch& patch,
                                         const std::string& who,
                                         std::optional<int64_t> expected_version = std::nullopt);
  // Several patches in one transaction (a calibration accept, issue 13): each as UpdateAnchor (its
  // own history row, version bump, optional expected_version), all or nothing. Every patch is
  // checked first; an anchor that fails inside the transaction (unknown id, version mismatch, a
  // device held elsewhere, a database error) rolls back every update and its status names it.
  // kInvalidArgument for an id given twice. Returns the records in the order of `updates`.
  Result<std::vector<AnchorRecord>> UpdateAnchors(std::span<const AnchorUpdate> updates,
                                                  const std::string& who);
  Status DeleteAnchor(const std::string& id, const std::string& who,
                           std::optional<int64_t> expected_version = std::nullopt);
  Result<AnchorRecord> GetAnchor(const std::string& id);
  Result<std::vector<AnchorRecord>> ListAnchors();  // ordered by id
  // Every audited change of `id` (also after deletion), oldest first.
  Result<std::vector<AnchorHistoryEntry>> AnchorHistory(const std::string& id);
  // Validates every row first (nothing is written if one is bad: message "line N: ..."), then adds
  // the anchors not yet in the store in one transaction, with `method` as their survey method.
  Result<SurveyImportReport> ImportSurvey(std::span<const SurveyRow> rows,
                                               SurveyImportMode mode, const std::string& who,
                                               const std::string& method = "csv import");

  // ---- devices ----
  // A Hello: creates a pending device, or refreshes firmware/hardware/last seen of a known one.
  // A pending device's key is replaced by the new one; a different key for an approved or rejected
  // device is refused with kFailedPrecondition (re-enrollment needs an operator). Durable.
  Result<DeviceUpsert> UpsertDevicePending(const DeviceHello& hello);
  // The same for a burst of Hellos (e.g. every board reconnecting after a gateway restart) in one
  // FULL-sync transaction: one fsync instead of one per board. The outer status is a database
  // failure (nothing written); each inner result is that Hello's outcome (a refused one writes
  // nothing for that board, the others are committed).
  Result<std::vector<Result<DeviceUpsert>>> UpsertDevicesPending(
      std::span<const DeviceHello> hellos);
  // Approves with a UWB short address (1..0xFFFE, unique: kAlreadyExists names the holder) and a
  // role. Durable.
  Result<DeviceRecord> ApproveDevice(uint64_t device_id, uint16_t short_address,
                                          DeviceRole role);
  // Rejects (also an approved device) and frees its short address. Durable.
  Result<DeviceRecord> RejectDevice(uint64_t device_id);
  Result<DeviceRecord> SetDeviceRole(uint64_t device_id, DeviceRole role);
  // Cheap: records last seen (and firmware version when given) in memory; written with the next
  // position flush. Touches of an unknown device are dropped at flush.
  void TouchDevice(uint64_t device_id, int64_t seen_at_ms,
                   std::optional<std::string> firmware_version = std::nullopt);
  // Records a ConfigAck: accepted raises acked_revision to max(acked, revision); refused keeps it
  // and stores `error`. Durable.
  Result<DeviceRecord> SetAckedRevision(uint64_t device_id, int64_t revision,
                                             ConfigOutcome outcome, const std::string& error = {});
  // A board's own antenna delay (issue 13: tag calibration): stores `ticks`, bumps settings_sequence
  // (the BoardSettings sequence to send) and appends a device_history row by `who` with old and new
  // value and `method` (e.g. "tag calibration 7 at (1.000, 2.000, 1.000) m"), in one transaction.
  // kNotFound for an unknown device. The same value again still makes a new sequence (a re-send).
  Result<DeviceRecord> SetDeviceAntennaDelay(uint64_t device_id, uint16_t ticks, const std::string& who,
                                             const std::string& method);
  // Records the BoardSettingsAck APPLIED of `sequence` (settings_acked_sequence). Durable.
  Result<DeviceRecord> SetSettingsAcked(uint64_t device_id, uint32_t sequence);
  // Every audited settings change of `device_id`, oldest first.
  Result<std::vector<DeviceHistoryEntry>> DeviceHistory(uint64_t device_id);
  // Both include not-yet-flushed touches.
  Result<DeviceRecord> GetDevice(uint64_t device_id);
  Result<std::vector<DeviceRecord>> ListDevices(
      std::optional<DeviceState> state = std::nullopt);  // ordered by device id (as stored)

  // ---- config revisions and settings (durable) ----
  // `summary_json` must be valid JSON. Returns the new revision number (> every earlier one).
  Result<int64_t> CreateConfigRevision(std::span<const uint8_t> config,
                                            const std::string& summary_json,
                                            const std::string& who, const std::string& reason);
  Result<ConfigRevision> LatestConfigRevision();  // kNotFound when there is none
  Result<ConfigRevision> GetConfigRevision(int64_t revision);
  // Schedule and filter settings etc.: `value_json` must be valid JSON.
  Status SetSetting(const std::string& key, const std::string& value_json,
                         const std::string& who);
  Result<SettingRecord> GetSetting(const std::string& key);
  Result<std::vector<SettingRecord>> ListSettings();  // ordered by key

  // ---- sites and floor plans (durable) ----
  Result<SiteRecord> CreateSite(const SiteFields& fields);
  // Replaces name, scale, origin, rotation and, with BoundsUpdate::kReplace, the bounds; the walls
  // and obstacles where `layout` says so (else the stored ones are kept).
  // kInvalidArgument naming the field ("site.bounds.floor: ...", "site.walls[2]: zero length") on
  // bad bounds or layout; nothing is written.
  Result<SiteRecord> UpdateSite(int64_t site_id, const SiteFields& fields, BoundsUpdate bounds,
                                LayoutUpdate layout = {});
  // Anchors of the site keep existing with site_id cleared.
  Status DeleteSite(int64_t site_id);
  Result<SiteRecord> GetSite(int64_t site_id);
  Result<std::vector<SiteRecord>> ListSites();
  // At most kMaxFloorPlanBytes; mime one of FloorPlan's list.
  Status SetFloorPlan(int64_t site_id, const FloorPlan& plan);
  Result<FloorPlan> GetFloorPlan(int64_t site_id);  // kNotFound when the site has none
  static constexpr size_t kMaxFloorPlanBytes = 32u << 20;

  // ---- API access tokens (durable; store_tokens.cpp) ----
  // kAlreadyExists for a duplicate id; kInvalidArgument for an unknown role or empty id/hash.
  Status AddApiToken(const ApiTokenRecord& token);
  Result<std::vector<ApiTokenRecord>> ListApiTokens();  // ordered by id
  Status DeleteApiToken(const std::string& id);  // kNotFound when absent
  // Not synchronous=FULL-critical: a lost last-used time is harmless. last_used_ms only moves
  // forward; unknown ids (revoked tokens) are skipped.
  Status TouchApiToken(const std::string& id, int64_t used_at_ms);
  // The same for many tokens in one transaction (the API's batched write, once a minute at most).
  Status TouchApiTokens(const std::vector<ApiTokenUse>& uses);

  // ---- firmware rollouts (durable; store_rollouts.cpp, issue 14) ----
  // Inserts the rollout (its id is given here: the returned record's), its boards and `event` (its
  // rollout_id set to the new id) in one transaction.
  Result<RolloutRecord> CreateRollout(const RolloutRecord& rollout, std::span<const RolloutBoardRecord> boards,
                                      RolloutEventRecord event);
  // One transaction: the rollout row when `rollout` is given, the board rows given, and the events.
  // kNotFound when a rollout or board row does not exist.
  Status RecordRolloutChange(const RolloutRecord* rollout, std::span<const RolloutBoardRecord> boards,
                             uint32_t rollout_id, std::span<const RolloutEventRecord> events);
  // Every rollout with its boards, oldest first.
  Result<std::vector<StoredRollout>> ListRollouts();
  // Whether a rollout uses the image: one pending, running or paused, or one with a board still
  // offered or downloading it (RolloutEngine::ImageInUse from the stored state; the firmware
  // repository refuses to delete such an image).
  Result<bool> RolloutUsesImage(uint32_t image_id);
  // The events of `rollout_id` (0: of every rollout) with seq > after_seq, oldest first, at most limit.
  Result<std::vector<RolloutEventRecord>> RolloutEvents(uint32_t rollout_id, int64_t after_seq, size_t limit);
  // ---- calibration runs (durable; store_calibration_runs.cpp, issue 13) ----
  // Inserts or replaces the run `record.run_id` (updated_at_ms set here), then deletes the oldest
  // runs (by started_at_ms, then run_id) beyond kMaxCalibrationRuns, in one transaction.
  // kInvalidArgument for run_id 0, an unknown state or options/result that are not valid JSON.
  Status SaveCalibrationRun(const CalibrationRunRecord& record);
  Result<CalibrationRunRecord> GetCalibrationRun(uint32_t run_id);  // kNotFound when absent (or pruned)
  // Newest first (started_at_ms, then run_id), at most `limit` (0: every kept run).
  Result<std::vector<CalibrationRunRecord>> ListCalibrationRuns(size_t limit = 0);
  static constexpr size_t kMaxCalibrationRuns = 50;
  // ---- tag calibrations (durable; store_tag_calibrations.cpp, issue 13) ----
  // As the calibration runs: inserts or replaces `record.calibration_id` (updated_at_ms set here),
  // then deletes the oldest beyond kMaxTagCalibrations, in one transaction. kInvalidArgument for
  // calibration_id 0, device_id 0, an unknown state, a duration <= 0 or a result that is not JSON.
  Status SaveTagCalibration(const TagCalibrationRecord& record);
  Result<TagCalibrationRecord> GetTagCalibration(uint32_t calibration_id);  // kNotFound when absent (or pruned)
  // Newest first (started_at_ms, then calibration_id), at most `limit` (0: every kept one).
  Result<std::vector<TagCalibrationRecord>> ListTagCalibrations(size_t limit = 0);
  static constexpr size_t kMaxTagCalibrations = 50;

  // ---- firmware images (durable; store_firmware.cpp) ----
  // Metadata only: the blob is the firmware repository's (daemon/firmware). Returns the record with
  // its new id (id and, if 0, uploaded_at_ms are assigned). kAlreadyExists for a used file_name;
  // kInvalidArgument for an empty version or file name.
  Result<FirmwareImageRecord> AddFirmwareImage(const FirmwareImageRecord& image);
  Result<std::vector<FirmwareImageRecord>> ListFirmwareImages();  // ordered by id
  Result<FirmwareImageRecord> GetFirmwareImage(int64_t id);       // kNotFound when absent
  Status DeleteFirmwareImage(int64_t id);                         // kNotFound when absent

  // ---- position history (batched, see Durability above) ----
  // Validates (finite numbers) and buffers; flushes when the batch is full (that flush's error is
  // returned; the samples stay buffered for the next attempt).
  Status AppendPositions(std::span<const PositionRecord> samples);
  // Writes buffered samples and last-seen updates in one synchronous=NORMAL transaction.
  Status FlushPositions();
  size_t buffered_positions() const { return pending_positions_.size(); }
  // Samples dropped because flushes kept failing and the buffer exceeded kMaxBufferedBatches
  // batches (the oldest are dropped first).
  uint64_t dropped_positions() const { return dropped_positions_; }
  static constexpr size_t kMaxBufferedBatches = 64;
  // Samples of `tag_id` with t0_ns <= t_ns < t1_ns, oldest first, at most `limit`, optionally of one
  // source. Flushes first.
  Result<std::vector<PositionRecord>> QueryPositions(
      uint64_t tag_id, int64_t t0_ns, int64_t t1_ns, size_t limit,
      std::optional<PositionSource> source = std::nullopt);
  // The newest sample of every tag and source (kept even when retention removed the history).
  // Flushes first.
  Result<std::vector<PositionRecord>> LatestPositions();
  // Retention and downsampling of the history, relative to `now_ns`; one transaction per tag so
  // the writer is never blocked for long. Flushes first.
  Result<PruneReport> PruneHistory(const HistoryPolicy& policy, int64_t now_ns);

 private:
  struct PendingTouch {
    int64_t seen_at_ms = 0;
    std::optional<std::string> firmware_version;
  };

  Store(std::string path, StoreOptions options, std::unique_ptr<Database> db, int lock_fd);
  int64_t Now() const;
  void FlushLocked();  // throws SqliteError
  void ApplyTouch(DeviceRecord& device) const;
  std::optional<DeviceRecord> LoadDevice(uint64_t device_id);  // throws
  Result<DeviceUpsert> UpsertLocked(const DeviceHello& hello);  // in a transaction; throws
  std::optional<AnchorRecord> LoadAnchor(const std::string& id);  // throws
  void InsertAnchor(const AnchorFields& fields, const std::string& who, int64_t now);  // throws
  // UpdateAnchor's work inside the caller's transaction (values already validated); throws.
  Result<AnchorRecord> ApplyAnchorPatch(const std::string& id, const AnchorPatch& patch,
                                        const std::string& who,
                                        std::optional<int64_t> expected_version, int64_t now);
  std::optional<SiteRecord> LoadSite(int64_t site_id);  // throws

  std::string path_;
  StoreOptions options_;
  std::unique_ptr<Database> db_;
  int lock_fd_ = -1;
  std::vector<PositionRecord> pending_positions_;
  std::unordered_map<uint64_t, PendingTouch> pending_touches_;
  uint64_t dropped_positions_ = 0;
};

}  // namespace uwb
