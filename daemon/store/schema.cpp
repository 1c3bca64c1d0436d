#include "daemon/store/schema.h"

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace uwb {
namespace {

// v1: sites, anchors + audit, devices, config revisions, settings.
constexpr const char* kV1 = R"sql(
CREATE TABLE sites(
  id              INTEGER PRIMARY KEY,
  name            TEXT NOT NULL UNIQUE,
  floor_plan      BLOB,
  floor_plan_mime TEXT,
  scale_px_per_m  REAL NOT NULL,
  origin_x_px     REAL NOT NULL,
  origin_y_px     REAL NOT NULL,
  rotation_rad    REAL NOT NULL,
  created_at_ms   INTEGER NOT NULL,
  updated_at_ms   INTEGER NOT NULL
);
CREATE TABLE anchors(
  id                  TEXT PRIMARY KEY CHECK(length(id) BETWEEN 1 AND 32),
  site_id             INTEGER REFERENCES sites(id) ON DELETE SET NULL,
  x_m                 REAL NOT NULL,
  y_m                 REAL NOT NULL,
  z_m                 REAL NOT NULL,
  antenna_delay_ticks INTEGER NOT NULL CHECK(antenna_delay_ticks BETWEEN 0 AND 65535),
  device_id           INTEGER,
  surveyed_at_ms      INTEGER,
  method              TEXT NOT NULL DEFAULT '',
  notes               TEXT NOT NULL DEFAULT '',
  version             INTEGER NOT NULL DEFAULT 1,
  created_at_ms       INTEGER NOT NULL,
  updated_at_ms       INTEGER NOT NULL
);
CREATE UNIQUE INDEX anchors_by_device ON anchors(device_id) WHERE device_id IS NOT NULL;
CREATE TABLE anchor_history(
  seq          INTEGER PRIMARY KEY AUTOINCREMENT,
  anchor_id    TEXT NOT NULL,
  action       TEXT NOT NULL CHECK(action IN ('create', 'update', 'delete')),
  who          TEXT NOT NULL,
  at_ms        INTEGER NOT NULL,
  changes_json TEXT NOT NULL
);
CREATE INDEX anchor_history_by_anchor ON anchor_history(anchor_id, seq);
CREATE TABLE devices(
  device_id        INTEGER PRIMARY KEY,
  role             TEXT CHECK(role IN ('tag', 'anchor')),
  public_key       BLOB NOT NULL CHECK(length(public_key) = 32),
  state            TEXT NOT NULL CHECK(state IN ('pending', 'approved', 'rejected')),
  firmware_version TEXT NOT NULL DEFAULT '',
  last_seen_ms     INTEGER,
  short_address    INTEGER UNIQUE CHECK(short_address BETWEEN 0 AND 65534),
  acked_revision   INTEGER,
  created_at_ms    INTEGER NOT NULL
);
CREATE TABLE config_revisions(
  revision      INTEGER PRIMARY KEY AUTOINCREMENT,
  created_at_ms INTEGER NOT NULL,
  who           TEXT NOT NULL,
  config        BLOB NOT NULL,
  summary_json  TEXT NOT NULL,
  reason        TEXT NOT NULL
);
CREATE TABLE settings(
  key           TEXT PRIMARY KEY,
  value_json    TEXT NOT NULL,
  updated_at_ms INTEGER NOT NULL,
  who           TEXT NOT NULL
);
)sql";

// v2: hardware revision and the outcome of the last config push per device; state index.
constexpr const char* kV2 = R"sql(
ALTER TABLE devices ADD COLUMN hardware_revision TEXT NOT NULL DEFAULT '';
ALTER TABLE devices ADD COLUMN last_result_revision INTEGER;
ALTER TABLE devices ADD COLUMN last_config_result TEXT CHECK(last_config_result IN ('accepted', 'refused'));
ALTER TABLE devices ADD COLUMN last_config_error TEXT;
CREATE INDEX devices_by_state ON devices(state);
)sql";

// v3: position history (clustered by tag and time) and the latest position per tag and source.
constexpr const char* kV3 = R"sql(
CREATE TABLE position_history(
  tag_id  INTEGER NOT NULL,
  t_ns    INTEGER NOT NULL,
  source  INTEGER NOT NULL CHECK(source IN (0, 1)),
  x_m REAL NOT NULL, y_m REAL NOT NULL, z_m REAL NOT NULL,
  cxx REAL NOT NULL, cxy REAL NOT NULL, cxz REAL NOT NULL,
  cyy REAL NOT NULL, cyz REAL NOT NULL, czz REAL NOT NULL,
  quality REAL NOT NULL,
  PRIMARY KEY(tag_id, t_ns, source)
) WITHOUT ROWID;
CREATE TABLE position_latest(
  tag_id  INTEGER NOT NULL,
  source  INTEGER NOT NULL CHECK(source IN (0, 1)),
  t_ns    INTEGER NOT NULL,
  x_m REAL NOT NULL, y_m REAL NOT NULL, z_m REAL NOT NULL,
  cxx REAL NOT NULL, cxy REAL NOT NULL, cxz REAL NOT NULL,
  cyy REAL NOT NULL, cyz REAL NOT NULL, czz REAL NOT NULL,
  quality REAL NOT NULL,
  PRIMARY KEY(tag_id, source)
) WITHOUT ROWID;
)sql";

// v4: API access tokens (issue 5). Only the token's hash is stored.
constexpr const char* kV4 = R"sql(
CREATE TABLE api_tokens(
  id            TEXT PRIMARY KEY,
  name          TEXT NOT NULL,
  role          TEXT NOT NULL CHECK(role IN ('viewer', 'operator', 'admin')),
  secret_hash   BLOB NOT NULL,
  created_at_ms INTEGER NOT NULL,
  created_by    TEXT NOT NULL,
  last_used_ms  INTEGER
) WITHOUT ROWID;
)sql";

// v5: site bounds (issue 11): the floor polygon and height range where a tag can be, as JSON
// {"floor":[[x_m,y_m],...],"z_min_m":..,"z_max_m":..}; NULL = no bounds (docs/formats.md).
constexpr const char* kV5 = R"sql(
ALTER TABLE sites ADD COLUMN bounds_json TEXT CHECK(bounds_json IS NULL OR json_valid(bounds_json));
)sql";

// v6: the site's radio layout (issue 12): walls and obstacle prisms as JSON arrays
// (docs/formats.md); NULL = none.
constexpr const char* kV6 = R"sql(
ALTER TABLE sites ADD COLUMN walls_json TEXT CHECK(walls_json IS NULL OR json_valid(walls_json));
ALTER TABLE sites ADD COLUMN obstacles_json TEXT CHECK(obstacles_json IS NULL OR json_valid(obstacles_json));
)sql";

// v7: firmware rollouts (issue 14; daemon/store/rollout_records.h): the rollout, every board's state
// in it, and every state change as an event.
constexpr const char* kV7 = R"sql(
CREATE TABLE rollouts(
  id                  INTEGER PRIMARY KEY AUTOINCREMENT,
  image_id            INTEGER NOT NULL CHECK(image_id > 0),
  image_version       TEXT NOT NULL,
  target_kind         TEXT NOT NULL CHECK(target_kind IN ('role', 'hardware_revision', 'boards')),
  target_value        TEXT NOT NULL,
  waves               TEXT NOT NULL,
  max_failure_ratio   REAL NOT NULL CHECK(max_failure_ratio BETWEEN 0 AND 1),
  max_anchors_down    INTEGER NOT NULL CHECK(max_anchors_down >= 1),
  download_timeout_ms INTEGER NOT NULL,
  apply_timeout_ms    INTEGER NOT NULL,
  apply_delay_ms      INTEGER NOT NULL,
  state               TEXT NOT NULL CHECK(state IN ('pending', 'running', 'paused', 'halted', 'aborted', 'completed')),
  current_wave        INTEGER NOT NULL,
  wave_count          INTEGER NOT NULL,
  reason              TEXT NOT NULL DEFAULT '',
  created_by          TEXT NOT NULL,
  created_at_ms       INTEGER NOT NULL,
  updated_at_ms       INTEGER NOT NULL
);
CREATE INDEX rollouts_by_image ON rollouts(image_id, state);
CREATE TABLE rollout_boards(
  rollout_id     INTEGER NOT NULL REFERENCES rollouts(id) ON DELETE CASCADE,
  device_id      INTEGER NOT NULL,
  wave           INTEGER NOT NULL,
  anchor         INTEGER NOT NULL CHECK(anchor IN (0, 1)),
  site_id        INTEGER NOT NULL,
  state          TEXT NOT NULL CHECK(state IN ('queued', 'offered', 'downloading', 'ready', 'applying', 'trial',
                                               'succeeded', 'failed', 'rolled_back', 'skipped')),
  reason         TEXT NOT NULL DEFAULT '',
  from_version   TEXT NOT NULL DEFAULT '',
  bytes_received INTEGER NOT NULL DEFAULT 0,
  updated_at_ms  INTEGER NOT NULL,
  PRIMARY KEY(rollout_id, device_id)
) WITHOUT ROWID;
CREATE TABLE rollout_events(
  seq        INTEGER PRIMARY KEY AUTOINCREMENT,
  rollout_id INTEGER NOT NULL,
  device_id  INTEGER NOT NULL,
  at_ms      INTEGER NOT NULL,
  state      TEXT NOT NULL,
  detail     TEXT NOT NULL
);
CREATE INDEX rollout_events_by_rollout ON rollout_events(rollout_id, seq);
)sql";

// v8: the firmware repository (issue 14; daemon/firmware/firmware_repository.h): one row per
// uploaded image, its blob in <state_dir>/firmware/<file_name>. Deleting an image deletes the row.
constexpr const char* kV8 = R"sql(
CREATE TABLE firmware_images(
  id                INTEGER PRIMARY KEY AUTOINCREMENT,
  version           TEXT NOT NULL,
  hardware_revision INTEGER NOT NULL CHECK(hardware_revision BETWEEN 0 AND 65535),
  security_version  INTEGER NOT NULL CHECK(security_version >= 0),
  payload_size      INTEGER NOT NULL CHECK(payload_size > 0),
  sha256            BLOB NOT NULL CHECK(length(sha256) = 32),
  signer_key_id     BLOB NOT NULL CHECK(length(signer_key_id) = 8),
  file_name         TEXT NOT NULL UNIQUE,
  uploaded_at_ms    INTEGER NOT NULL,
  uploaded_by       TEXT NOT NULL
);
)sql";

// v9: a board's own settings (issue 13, tag calibration; docs/protocol.md "Board settings"): its
// antenna delay (NULL: never set, the board's provisioned one), the BoardSettings sequence of the
// stored value and the one the board acked last; and the audit history of every change, shaped as
// anchor_history's ({"field": {"old": a, "new": b}}, plus "method").
constexpr const char* kV9 = R"sql(
ALTER TABLE devices ADD COLUMN antenna_delay_ticks INTEGER
  CHECK(antenna_delay_ticks IS NULL OR antenna_delay_ticks BETWEEN 0 AND 65535);
ALTER TABLE devices ADD COLUMN settings_sequence INTEGER NOT NULL DEFAULT 0 CHECK(settings_sequence >= 0);
ALTER TABLE devices ADD COLUMN settings_acked_sequence INTEGER NOT NULL DEFAULT 0;
CREATE TABLE device_history(
  seq          INTEGER PRIMARY KEY AUTOINCREMENT,
  device_id    INTEGER NOT NULL,
  who          TEXT NOT NULL,
  at_ms        INTEGER NOT NULL,
  changes_json TEXT NOT NULL
);
CREATE INDEX device_history_by_device ON device_history(device_id, seq);
)sql";


// v10: a rollout's apply time (issue 14; RolloutRecord::apply_not_before_ms): the boards reboot into
// the image at this wall-clock ms since the Unix epoch; 0 = as soon as they are ready.
constexpr const char* kV10 = R"sql(
ALTER TABLE rollouts ADD COLUMN apply_not_before_ms INTEGER NOT NULL DEFAULT 0 CHECK(apply_not_before_ms >= 0);
)sql";

// v11: calibration runs (issue 13; Store::SaveCalibrationRun): every run the gateway core started,
// written when it starts, when it finishes and on every accept, so a restart keeps the result and
// an operator can accept after it. Bounded by the store (kMaxCalibrationRuns, the newest kept).
constexpr const char* kV11 = R"sql(
CREATE TABLE calibration_runs(
  run_id            INTEGER PRIMARY KEY CHECK(run_id > 0),
  who               TEXT NOT NULL,
  options_json      TEXT NOT NULL,
  started_at_ms     INTEGER NOT NULL,
  finished_at_ms    INTEGER,
  state             TEXT NOT NULL CHECK(state IN ('planned', 'pushing', 'collecting', 'solving', 'done', 'failed')),
  message           TEXT NOT NULL DEFAULT '',
  result_json       TEXT NOT NULL,
  accepted_json     TEXT NOT NULL DEFAULT '[]',
  accepted_revision INTEGER NOT NULL DEFAULT 0,
  updated_at_ms     INTEGER NOT NULL
);
CREATE INDEX calibration_runs_by_start ON calibration_runs(started_at_ms, run_id);
)sql";

// v12: tag calibrations (issue 13; Store::SaveTagCalibration): every "tag T is at point P"
// calibration, written when it starts, when it finishes and when it is accepted, so a restart keeps
// the result (a DONE one can still be accepted) and the API lists them. Bounded by the store
// (kMaxTagCalibrations, the newest kept).
constexpr const char* kV12 = R"sql(
CREATE TABLE tag_calibrations(
  calibration_id      INTEGER PRIMARY KEY CHECK(calibration_id > 0),
  device_id           INTEGER NOT NULL,
  who                 TEXT NOT NULL,
  x_m                 REAL NOT NULL,
  y_m                 REAL NOT NULL,
  z_m                 REAL NOT NULL,
  duration_s          REAL NOT NULL CHECK(duration_s > 0),
  started_at_ms       INTEGER NOT NULL,
  finished_at_ms      INTEGER,
  state               TEXT NOT NULL CHECK(state IN ('collecting', 'done', 'failed')),
  message             TEXT NOT NULL DEFAULT '',
  current_delay_ticks INTEGER NOT NULL CHECK(current_delay_ticks BETWEEN 0 AND 65535),
  result_json         TEXT NOT NULL,
  accepted            INTEGER NOT NULL DEFAULT 0 CHECK(accepted IN (0, 1)),
  settings_sequence   INTEGER NOT NULL DEFAULT 0,
  updated_at_ms       INTEGER NOT NULL
);
CREATE INDEX tag_calibrations_by_start ON tag_calibrations(started_at_ms, calibration_id);
)sql";

constexpr Migration kMigrations[] = {{1, kV1}, {2, kV2}, {3, kV3}, {4, kV4}, {5, kV5}, {6, kV6}, {7, kV7}, {8, kV8},
                                     {9, kV9}, {10, kV10}, {11, kV11}, {12, kV12}};
// Versions 1..kSchemaVersion, each once, in order.
constexpr bool Contiguous() {
  for (size_t i = 0; i < sizeof(kMigrations) / sizeof(kMigrations[0]); ++i) {
    if (kMigrations[i].version != int(i) + 1) return false;
  }
  return true;
}
static_assert(Contiguous() && sizeof(kMigrations) / sizeof(kMigrations[0]) == kSchemaVersion);

}  // namespace

std::span<const Migration> Migrations() { return kMigrations; }

int ApplyMigrations(Database& db, int from, int to) {
  int applied = 0;
  for (const Migration& m : Migrations()) {
    if (m.version <= from || m.version > to) continue;
    Transaction txn(db, Durability::kFull);
    db.Exec(m.sql);
    db.Exec(("PRAGMA user_version=" + std::to_string(m.version)).c_str());
    txn.Commit();
    ++applied;
  }
  return applied;
}

namespace {

struct SchemaObject {
  std::string type;                           // table, index, view, trigger
  std::map<std::string, std::string> columns;  // tables: name -> "name type NOT NULL DEFAULT d PKn"
};

std::map<std::string, SchemaObject> ReadSchema(Database& db) {
  std::map<std::string, SchemaObject> out;
  {
    Statement s(db.raw(), "SELECT name, type FROM sqlite_schema WHERE name NOT LIKE 'sqlite\\_%' ESCAPE '\\'");
    while (s.Step()) out[s.Text(0)].type = s.Text(1);
  }
  for (auto& [name, object] : out) {
    if (object.type != "table") continue;
    Statement s(db.raw(), "SELECT name, type, \"notnull\", dflt_value, pk FROM pragma_table_xinfo(?1)");
    s.Bind(1, name);
    while (s.Step()) {
      object.columns[s.Text(0)] = s.Text(0) + " " + s.Text(1) + (s.Int(2) ? " NOT NULL" : "") +
                                  (s.IsNull(3) ? "" : " DEFAULT " + s.Text(3)) +
                                  (s.Int(4) ? " PK" + std::to_string(s.Int(4)) : "");
    }
  }
  return out;
}

}  // namespace

std::string SchemaDifference(Database& db, int version) {
  std::unique_ptr<Database> expected_db = Database::Open(":memory:", true);
  ApplyMigrations(*expected_db, 0, version);
  const std::map<std::string, SchemaObject> expected = ReadSchema(*expected_db);
  const std::map<std::string, SchemaObject> actual = ReadSchema(db);
  for (const auto& [name, want] : expected) {
    auto it = actual.find(name);
    if (it == actual.end()) return want.type + " " + name + " is missing";
    const SchemaObject& have = it->second;
    if (have.type != want.type) return name + " is a " + have.type + ", expected a " + want.type;
    for (const auto& [column, definition] : want.columns) {
      auto c = have.columns.find(column);
      if (c == have.columns.end()) return "table " + name + " has no column " + column;
      if (c->second != definition) {
        return "table " + name + " column " + column + " is '" + c->second + "', expected '" + definition + "'";
      }
    }
    for (const auto& [column, definition] : have.columns) {
      if (want.columns.find(column) == want.columns.end()) {
        return "table " + name + " has an unexpected column " + column;
      }
    }
  }
  for (const auto& [name, have] : actual) {
    if (expected.find(name) == expected.end()) return "unexpected " + have.type + " " + name;
  }
  return "";
}

}  // namespace uwb
