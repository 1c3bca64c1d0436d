// Records the gateway store reads and writes (see store.h).
//
// Units: positions in metres in the site frame (x east-ish, y, z up, as surveyed); times in
// milliseconds since the Unix epoch (`_ms`) except position samples (`t_ns`, nanoseconds since the
// Unix epoch, the daemon's time base); antenna delays in DW3000 ticks (~15.65 ps).
// Device ids are the boards' 64-bit ids; stored bit-for-bit in SQLite's signed 64-bit integers.
// Thread-safety: plain values.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/common/antenna_delay.h"
#include "core/geometry/site_bounds.h"

namespace uwb {

inline constexpr size_t kMaxAnchorIdLength = 32;
// kDefaultAntennaDelayTicks (core/common/antenna_delay.h): used when nothing else gives a delay.

// ---- anchors and their survey ----

// What a caller sets on an anchor. Anchor ids: 1..32 characters from [A-Za-z0-9_.:-].
struct AnchorFields {
  std::string id;
  std::optional<int64_t> site_id;  // sites.id, or none
  double x_m = 0;
  double y_m = 0;
  double z_m = 0;
  uint16_t antenna_delay_ticks = kDefaultAntennaDelayTicks;
  std::optional<uint64_t> device_id;  // the board installed at this anchor (at most one anchor each)
  std::optional<int64_t> surveyed_at_ms;
  std::string method;  // how it was surveyed, e.g. "total station", "tape", "csv import"
  std::string notes;
};

struct AnchorRecord {
  AnchorFields fields;
  int64_t version = 0;  // 1 on create, +1 on every update that changes something
  int64_t created_at_ms = 0;
  int64_t updated_at_ms = 0;
};

// A partial update: only the engaged members change. For nullable columns the inner optional is
// the new value and an engaged-but-empty inner optional sets the column to NULL.
struct AnchorPatch {
  std::optional<std::optional<int64_t>> site_id;
  std::optional<double> x_m;
  std::optional<double> y_m;
  std::optional<double> z_m;
  std::optional<uint16_t> antenna_delay_ticks;
  std::optional<std::optional<uint64_t>> device_id;
  std::optional<std::optional<int64_t>> surveyed_at_ms;
  std::optional<std::string> method;
  std::optional<std::string> notes;
};

// One anchor's patch of Store::UpdateAnchors.
struct AnchorUpdate {
  std::string id;
  AnchorPatch patch;
  std::optional<int64_t> expected_version;
};

enum class HistoryAction { kCreate, kUpdate, kDelete };
const char* HistoryActionName(HistoryAction action);  // "create" | "update" | "delete"

// One audited change. changes_json is an object with one member per changed field:
//   {"x_m": {"old": 1.0, "new": 1.25}, "notes": {"old": "", "new": "moved"}}
// "old" is null for a create and "new" is null for a delete (which lists every field).
struct AnchorHistoryEntry {
  int64_t seq = 0;  // strictly increasing over the whole table
  std::string anchor_id;
  HistoryAction action = HistoryAction::kCreate;
  std::string who;
  int64_t at_ms = 0;
  std::string changes_json;
};

// One survey row (CSV or API). `line` is where it came from (0 when not from a file).
struct SurveyRow {
  std::string id;
  double x_m = 0;
  double y_m = 0;
  double z_m = 0;
  std::optional<uint16_t> antenna_delay_ticks;
  std::optional<uint64_t> device_id;
  int line = 0;
};

enum class SurveyImportMode {
  kAddMissingOnly,  // add anchors not in the store; leave existing ones exactly as edited
};

struct SurveyImportReport {
  std::vector<std::string> added;
  std::vector<std::string> kept_existing;
};

// ---- devices ----

enum class DeviceRole { kTag, kAnchor };
enum class DeviceState { kPending, kApproved, kRejected };
const char* DeviceRoleName(DeviceRole role);    // "tag" | "anchor"
const char* DeviceStateName(DeviceState state);  // "pending" | "approved" | "rejected"

using PublicKey = std::array<uint8_t, 32>;  // X25519 public key

// What a board's Hello tells the gateway.
struct DeviceHello {
  uint64_t device_id = 0;
  PublicKey public_key{};
  std::string firmware_version;
  std::string hardware_revision;
  std::optional<DeviceRole> role;  // the role the board asks for, if any
  int64_t seen_at_ms = 0;
};

enum class ConfigOutcome { kAccepted, kRefused };

struct DeviceRecord {
  uint64_t device_id = 0;
  std::optional<DeviceRole> role;  // none until assigned
  PublicKey public_key{};
  DeviceState state = DeviceState::kPending;
  std::string firmware_version;
  std::string hardware_revision;
  std::optional<int64_t> last_seen_ms;
  std::optional<uint16_t> short_address;  // UWB short address, unique, 0..0xFFFE; set when approved
  std::optional<int64_t> acked_revision;  // highest config revision the board accepted
  std::optional<int64_t> last_result_revision;  // revision the last ConfigAck was about
  std::optional<ConfigOutcome> last_config_result;
  std::optional<std::string> last_config_error;  // the board's reason when refused
  int64_t created_at_ms = 0;
  // The board's own settings (BoardSettings, issue 13): its antenna delay, ticks (none: never set,
  // the board runs its provisioned one), the sequence of that value (0: none) and the sequence the
  // board acked last (equal: the board runs it).
  std::optional<uint16_t> antenna_delay_ticks;
  uint32_t settings_sequence = 0;
  uint32_t settings_acked_sequence = 0;
};

// One audited change of a device's own settings (device_history), oldest first.
struct DeviceHistoryEntry {
  int64_t seq = 0;
  uint64_t device_id = 0;
  std::string who;
  int64_t at_ms = 0;
  std::string changes_json;  // {"antenna_delay_ticks": {"old": 16385, "new": 16402}, "method": "..."}
};

struct DeviceUpsert {
  DeviceRecord device;
  bool created = false;  // a new pending device
};

// ---- config revisions and settings ----

struct ConfigRevision {
  int64_t revision = 0;  // 1, 2, ... strictly increasing, never reused
  int64_t created_at_ms = 0;
  std::string who;
  std::vector<uint8_t> config;  // the full config, opaque bytes (serialized protobuf)
  std::string summary_json;
  std::string reason;
};

struct SettingRecord {
  std::string key;
  std::string value_json;
  int64_t updated_at_ms = 0;
  std::string who;
};

// ---- sites ----

// A wall of the site's radio layout: a straight segment on the floor plan spanning z in
// [0, height_m]; each crossing costs attenuation_db. Site frame, metres.
struct SiteWall {
  Vector2 from{0, 0}, to{0, 0};
  double height_m = 3.0;
  double attenuation_db = 6.0;

  friend bool operator==(const SiteWall&, const SiteWall&) = default;
};

// An obstacle prism (rack, machine): a floor polygon of 3..16 vertices extruded over
// z in [z_min_m, z_max_m]. Site frame, metres. `name` is a label (at most 64 bytes).
struct SiteObstacle {
  std::vector<Vector2> footprint;
  double z_min_m = 0;
  double z_max_m = 3.0;
  double attenuation_db = 10.0;
  std::string name;

  friend bool operator==(const SiteObstacle&, const SiteObstacle&) = default;
};

inline constexpr size_t kMaxSiteWalls = 256;
inline constexpr size_t kMaxSiteObstacles = 256;
inline constexpr size_t kMaxObstacleNameLength = 64;

// Floor plan placement: the image pixel at (column, row), row 0 at the top, maps to the site frame by
//   site = R(rotation_rad) * (column - origin_x_px, origin_y_px - row) / scale_px_per_m
// i.e. origin_px is the pixel of the site origin, image up is site +y (not mirrored) and rotation
// turns image axes into site axes (as the dashboard draws it, web/README.md).
struct SiteFields {
  std::string name;  // 1..64 characters, unique
  double scale_px_per_m = 1;  // > 0
  double origin_x_px = 0;
  double origin_y_px = 0;
  double rotation_rad = 0;
  // Where a tag can be (core/geometry/site_bounds.h: floor polygon, height range; site frame,
  // metres); empty = no bounds. Must pass SiteBounds::Validate (also after rounding to float, as
  // ConfigPush carries it), every value within 10 km.
  SiteBounds bounds;
  // The radio layout (daemon/scheduling/site_rf.h, issue 12): walls and obstacle prisms, site frame,
  // metres; at most kMaxSiteWalls / kMaxSiteObstacles. Validated by ValidateSiteLayout.
  std::vector<SiteWall> walls;
  std::vector<SiteObstacle> obstacles;
};

// Store::UpdateSite: whether SiteFields::bounds replaces the stored bounds.
enum class BoundsUpdate { kKeep, kReplace };

// Store::UpdateSite: which of SiteFields::walls / obstacles replace the stored ones (the others
// are kept).
struct LayoutUpdate {
  bool walls = false;
  bool obstacles = false;
};

struct SiteRecord {
  int64_t id = 0;
  SiteFields fields;
  std::optional<std::string> floor_plan_mime;  // set when a floor plan is stored
  int64_t floor_plan_bytes = 0;
  int64_t created_at_ms = 0;
  int64_t updated_at_ms = 0;
};

struct FloorPlan {
  std::string mime;  // "image/png", "image/jpeg", "image/svg+xml", "image/webp"
  std::vector<uint8_t> bytes;
};

// ---- API access tokens ----

// One bearer token of the API. Only a hash of the secret is stored (daemon/api/token_auth.h).
struct ApiTokenRecord {
  std::string id;            // public id (the token's prefix), unique
  std::string name;
  std::string role;          // "viewer" | "operator" | "admin"
  std::vector<uint8_t> secret_hash;
  int64_t created_at_ms = 0;
  std::string created_by;
  std::optional<int64_t> last_used_ms;
};

// ---- calibration runs (issue 13; table calibration_runs, migration 11) ----

// One anchor calibration run as the gateway core persists it (daemon/core/calibration_record.h
// makes and reads these). The store keeps the JSON texts opaque (checked to be valid JSON only).
struct CalibrationRunRecord {
  uint32_t run_id = 0;                 // the core's run id (unique)
  std::string who;                     // who started it
  std::string options_json;            // CalibrationOptions
  int64_t started_at_ms = 0;           // wall clock, ms since the Unix epoch
  std::optional<int64_t> finished_at_ms;  // set once done / failed
  std::string state;                   // "planned", "pushing", "collecting", "solving", "done", "failed"
  std::string message;                 // failure or the solver's summary
  std::string result_json;             // the run's anchors, progress and result (calibration_record.h)
  std::vector<std::string> accepted;   // anchors accepted so far
  int64_t accepted_revision = 0;       // the revision of the latest accept, 0: none
  int64_t updated_at_ms = 0;           // set by the store on every save
};

// ---- tag calibrations (issue 13; table tag_calibrations, migration 12) ----

// One "tag T is at point P" calibration as the gateway core persists it
// (daemon/core/tag_calibration_record.h makes and reads these). result_json is opaque to the store
// (checked to be valid JSON only).
struct TagCalibrationRecord {
  uint32_t calibration_id = 0;         // the core's id (unique)
  uint64_t device_id = 0;              // the tag
  std::string who;                     // who started it
  double x_m = 0, y_m = 0, z_m = 0;    // the surveyed point, site frame
  double duration_s = 10;              // collection time asked
  int64_t started_at_ms = 0;           // wall clock, ms since the Unix epoch
  std::optional<int64_t> finished_at_ms;  // set once done / failed
  std::string state;                   // "collecting", "done", "failed"
  std::string message;                 // failure or the solver's summary
  uint16_t current_delay_ticks = 0;    // the tag's register the calibration started from
  std::string result_json;             // anchors, progress counts and result (tag_calibration_record.h)
  bool accepted = false;
  uint32_t settings_sequence = 0;      // the BoardSettings sent on accept
  int64_t updated_at_ms = 0;           // set by the store on every save
};

// ---- firmware images (issue 14; table firmware_images, migration 8) ----

// One image of the firmware repository: the decoded header's fields and where the blob is.
struct FirmwareImageRecord {
  int64_t id = 0;                     // 1.., assigned by the store, never reused
  std::string version;                // "MAJOR.MINOR.PATCH"
  uint16_t hardware_revision = 0;
  uint32_t security_version = 0;
  uint32_t payload_size = 0;          // bytes after the 160-byte header
  std::array<uint8_t, 32> sha256{};   // of the payload
  std::array<uint8_t, 8> signer_key_id{};
  std::string file_name;              // in <state_dir>/firmware/
  int64_t uploaded_at_ms = 0;
  std::string uploaded_by;
};

// A token's last use, as the API records it (daemon/api/token_use.h): id and ms since the Unix epoch.
struct ApiTokenUse {
  std::string id;
  int64_t used_at_ms = 0;
};

// ---- position history ----

enum class PositionSource : uint8_t { kServer = 0, kTag = 1 };

struct PositionRecord {
  uint64_t tag_id = 0;
  int64_t t_ns = 0;  // ns since the Unix epoch
  PositionSource source = PositionSource::kServer;
  double x_m = 0;
  double y_m = 0;
  double z_m = 0;
  std::array<double, 6> cov_m2{};  // upper triangle of the 3x3 covariance: xx xy xz yy yz zz
  double quality = 0;              // estimator quality figure, caller-defined scale
};

// Maintenance of the position history (both are optional).
struct HistoryPolicy {
  std::optional<int> retention_days;  // delete samples older than this
  // Keep at most one sample per tag and source per `downsample_interval_ms` (the earliest in each
  // aligned interval) among the samples older than `downsample_older_than_ms`.
  std::optional<int64_t> downsample_interval_ms;
  int64_t downsample_older_than_ms = 0;
};

struct PruneReport {
  int64_t deleted_by_retention = 0;
  int64_t deleted_by_downsampling = 0;
};

}  // namespace uwb
