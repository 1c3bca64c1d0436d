// Store: anchors, their survey, the audit history and survey import.
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"
#include "daemon/store/validation.h"

namespace uwb {

using store_internal::DeviceIdText;
using store_internal::FromDb;
using store_internal::Guard;
using store_internal::ToDb;
using Json = nlohmann::json;

namespace {

constexpr const char* kSelectAnchor =
    "SELECT id, site_id, x_m, y_m, z_m, antenna_delay_ticks, device_id, surveyed_at_ms, method,"
    " notes, version, created_at_ms, updated_at_ms FROM anchors";

// ?1 id, ?2..?10 the fields (site, position, delay, device, survey date, method, notes), ?11 now:
// the parameters of both the INSERT and the UPDATE of an anchor row.
void BindAnchorRow(Statement& s, const std::string& id, const AnchorFields& f, int64_t now) {
  s.Bind(1, id);
  s.Bind(2, f.site_id);
  s.Bind(3, f.x_m);
  s.Bind(4, f.y_m);
  s.Bind(5, f.z_m);
  s.Bind(6, static_cast<int64_t>(f.antenna_delay_ticks));
  if (f.device_id) s.Bind(7, ToDb(*f.device_id)); else s.BindNull(7);
  s.Bind(8, f.surveyed_at_ms);
  s.Bind(9, f.method);
  s.Bind(10, f.notes);
  s.Bind(11, now);
}

AnchorRecord ReadAnchor(const Statement& s) {
  AnchorRecord r;
  r.fields.id = s.Text(0);
  r.fields.site_id = s.OptInt(1);
  r.fields.x_m = s.Real(2);
  r.fields.y_m = s.Real(3);
  r.fields.z_m = s.Real(4);
  r.fields.antenna_delay_ticks = static_cast<uint16_t>(s.Int(5));
  if (!s.IsNull(6)) r.fields.device_id = FromDb(s.Int(6));
  r.fields.surveyed_at_ms = s.OptInt(7);
  r.fields.method = s.Text(8);
  r.fields.notes = s.Text(9);
  r.version = s.Int(10);
  r.created_at_ms = s.Int(11);
  r.updated_at_ms = s.Int(12);
  return r;
}

// The audited fields of an anchor as a JSON object (device id as hex text: JSON readers lose u64).
Json FieldsJson(const AnchorFields& f) {
  Json j = Json::object();
  j["site_id"] = f.site_id ? Json(*f.site_id) : Json(nullptr);
  j["x_m"] = f.x_m;
  j["y_m"] = f.y_m;
  j["z_m"] = f.z_m;
  j["antenna_delay_ticks"] = f.antenna_delay_ticks;
  j["device_id"] = f.device_id ? Json(DeviceIdText(*f.device_id)) : Json(nullptr);
  j["surveyed_at_ms"] = f.surveyed_at_ms ? Json(*f.surveyed_at_ms) : Json(nullptr);
  j["method"] = f.method;
  j["notes"] = f.notes;
  return j;
}

// {"field": {"old": a, "new": b}} for every field whose value differs; a missing side is null.
Json Changes(const Json& old_fields, const Json& new_fields) {
  Json changes = Json::object();
  const Json& keys = old_fields.is_object() ? old_fields : new_fields;
  for (const auto& [key, unused] : keys.items()) {
    const Json o = old_fields.is_object() ? old_fields.at(key) : Json(nullptr);
    const Json n = new_fields.is_object() ? new_fields.at(key) : Json(nullptr);
    if (o != n || !old_fields.is_object() || !new_fields.is_object()) {
      changes[key] = {{"old", o}, {"new", n}};
    }
  }
  return changes;
}

void InsertHistory(Database& db, const std::string& id, HistoryAction action,
                   const std::string& who, int64_t now, const Json& changes) {
  auto s = db.Prepare(
      "INSERT INTO anchor_history(anchor_id, action, who, at_ms, changes_json)"
      " VALUES(?1, ?2, ?3, ?4, ?5)");
  s->Bind(1, id);
  s->Bind(2, HistoryActionName(action));
  s->Bind(3, who);
  s->Bind(4, now);
  s->Bind(5, changes.dump());
  s->Run();
}

// The anchor holding `device_id`, other than `except_id`.
std::optional<std::string> AnchorOfDevice(Database& db, uint64_t device_id,
                                          const std::string& except_id) {
  auto s = db.Prepare("SELECT id FROM anchors WHERE device_id = ?1 AND id <> ?2");
  s->Bind(1, ToDb(device_id));
  s->Bind(2, except_id);
  if (!s->Step()) return std::nullopt;
  return s->Text(0);
}

bool SiteExists(Database& db, int64_t site_id) {
  auto s = db.Prepare("SELECT 1 FROM sites WHERE id = ?1");
  s->Bind(1, site_id);
  return s->Step();
}

// Device and site references of `f` (for anchor `f.id`); OK or the error to return.
Status CheckReferences(Database& db, const AnchorFields& f) {
  if (f.device_id) {
    if (auto other = AnchorOfDevice(db, *f.device_id, f.id)) {
      return {StatusCode::kAlreadyExists, "anchor " + f.id + ": device_id " +
                                              DeviceIdText(*f.device_id) +
                                              " is already at anchor " + *other};
    }
  }
  if (f.site_id && !SiteExists(db, *f.site_id)) {
    return {StatusCode::kNotFound,
            "anchor " + f.id + ": site_id " + std::to_string(*f.site_id) + " does not exist"};
  }
  return Status::Ok();
}

Status NoAnchor(const std::string& id) {
  return {StatusCode::kNotFound, "anchor " + id + " not found"};
}

Status CheckVersion(const AnchorRecord& r, std::optional<int64_t> expected) {
  if (expected && *expected != r.version) {
    return {StatusCode::kFailedPrecondition,
            "anchor " + r.fields.id + " is at version " + std::to_string(r.version) +
                ", expected_version was " + std::to_string(*expected)};
  }
  return Status::Ok();
}

}  // namespace

std::optional<AnchorRecord> Store::LoadAnchor(const std::string& id) {
  auto s = db_->Prepare(std::string(kSelectAnchor) + " WHERE id = ?1");
  s->Bind(1, id);
  if (!s->Step()) return std::nullopt;
  return ReadAnchor(*s);
}

void Store::InsertAnchor(const AnchorFields& f, const std::string& who, int64_t now) {
  auto s = db_->Prepare(
      "INSERT INTO anchors(id, site_id, x_m, y_m, z_m, antenna_delay_ticks, device_id,"
      " surveyed_at_ms, method, notes, version, created_at_ms, updated_at_ms)"
      " VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, 1, ?11, ?11)");
  BindAnchorRow(*s, f.id, f, now);
  s->Run();
  InsertHistory(*db_, f.id, HistoryAction::kCreate, who, now, Changes(nullptr, FieldsJson(f)));
}

Result<AnchorRecord> Store::AddAnchor(const AnchorFields& fields, const std::string& who) {
  if (Status s = ValidateAnchorFields(fields); !s.ok()) return s;
  return Guard("add anchor " + fields.id, [&]() -> Result<AnchorRecord> {
    Transaction txn(*db_, Durability::kFull);
    if (LoadAnchor(fields.id)) {
      return Status(StatusCode::kAlreadyExists, "anchor " + fields.id + " already exists");
    }
    if (Status s = CheckReferences(*db_, fields); !s.ok()) return s;
    InsertAnchor(fields, who, Now());
    std::optional<AnchorRecord> record = LoadAnchor(fields.id);
    txn.Commit();
    return std::move(*record);
  });
}

namespace {

// The values of `patch` the boards enforce (core/geometry/anchor_limits.h), named for anchor `id`.
Status ValidatePatch(const std::string& id, const AnchorPatch& patch) {
  for (auto [name, v] : {std::pair{"x_m", patch.x_m}, std::pair{"y_m", patch.y_m},
                         std::pair{"z_m", patch.z_m}}) {
    if (!v) continue;
    if (Status s = ValidateAnchorCoordinate(name, *v); !s.ok()) {
      return Status(s.code(), "anchor " + id + ": " + s.message());
    }
  }
  if (patch.antenna_delay_ticks) {
    if (Status s = ValidateAntennaDelay("antenna_delay_ticks", *patch.antenna_delay_ticks); !s.ok()) {
      return Status(s.code(), "anchor " + id + ": " + s.message());
    }
  }
  return Status::Ok();
}

}  // namespace

Result<AnchorRecord> Store::ApplyAnchorPatch(const std::string& id, const AnchorPatch& patch,
                                             const std::string& who,
                                             std::optional<int64_t> expected_version,
                                             int64_t now) {
  std::optional<AnchorRecord> current = LoadAnchor(id);
  if (!current) return NoAnchor(id);
  if (Status s = CheckVersion(*current, expected_version); !s.ok()) return s;
  AnchorFields f = current->fields;
  if (patch.site_id) f.site_id = *patch.site_id;
  if (patch.x_m) f.x_m = *patch.x_m;
  if (patch.y_m) f.y_m = *patch.y_m;
  if (patch.z_m) f.z_m = *patch.z_m;
  if (patch.antenna_delay_ticks) f.antenna_delay_ticks = *patch.antenna_delay_ticks;
  if (patch.device_id) f.device_id = *patch.device_id;
  if (patch.surveyed_at_ms) f.surveyed_at_ms = *patch.surveyed_at_ms;
  if (patch.method) f.method = *patch.method;
  if (patch.notes) f.notes = *patch.notes;
  const Json changes = Changes(FieldsJson(current->fields), FieldsJson(f));
  if (changes.empty()) return std::move(*current);
  if (Status s = CheckReferences(*db_, f); !s.ok()) return s;
  {
    auto s = db_->Prepare(
        "UPDATE anchors SET site_id = ?2, x_m = ?3, y_m = ?4, z_m = ?5,"
        " antenna_delay_ticks = ?6, device_id = ?7, surveyed_at_ms = ?8, method = ?9,"
        " notes = ?10, version = version + 1, updated_at_ms = ?11 WHERE id = ?1");
    BindAnchorRow(*s, id, f, now);
    s->Run();
  }
  InsertHistory(*db_, id, HistoryAction::kUpdate, who, now, changes);
  return std::move(*LoadAnchor(id));
}

Result<AnchorRecord> Store::UpdateAnchor(const std::string& id, const AnchorPatch& patch,
                                              const std::string& who,
                                              std::optional<int64_t> expected_version) {
  if (Status s = ValidatePatch(id, patch); !s.ok()) return s;
  return Guard("update anchor " + id, [&]() -> Result<AnchorRecord> {
    Transaction txn(*db_, Durability::kFull);
    auto r = ApplyAnchorPatch(id, patch, who, expected_version, Now());
    if (r.ok()) txn.Commit();
    return r;
  });
}

Result<std::vector<AnchorRecord>> Store::UpdateAnchors(std::span<const AnchorUpdate> updates,
                                                       const std::string& who) {
  std::set<std::string> seen;
  for (const AnchorUpdate& u : updates) {
    if (!seen.insert(u.id).second) {
      return Status(StatusCode::kInvalidArgument, "anchor " + u.id + " appears twice in one update");
    }
    if (Status s = ValidatePatch(u.id, u.patch); !s.ok()) return s;
  }
  return Guard("update anchors", [&]() -> Result<std::vector<AnchorRecord>> {
    Transaction txn(*db_, Durability::kFull);
    const int64_t now = Now();
    std::vector<AnchorRecord> out;
    out.reserve(updates.size());
    for (const AnchorUpdate& u : updates) {
      auto r = ApplyAnchorPatch(u.id, u.patch, who, u.expected_version, now);
      if (!r.ok()) return r.status();  // the transaction rolls back: nothing of `updates` is kept
      out.push_back(std::move(r).value());
    }
    txn.Commit();
    return out;
  });
}

Status Store::DeleteAnchor(const std::string& id, const std::string& who,
                                std::optional<int64_t> expected_version) {
  return Guard("delete anchor " + id, [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    std::optional<AnchorRecord> current = LoadAnchor(id);
    if (!current) return NoAnchor(id);
    if (Status s = CheckVersion(*current, expected_version); !s.ok()) return s;
    {
      auto s = db_->Prepare("DELETE FROM anchors WHERE id = ?1");
      s->Bind(1, id);
      s->Run();
    }
    InsertHistory(*db_, id, HistoryAction::kDelete, who, Now(),
                  Changes(FieldsJson(current->fields), nullptr));
    txn.Commit();
    return Status::Ok();
  });
}

Result<AnchorRecord> Store::GetAnchor(const std::string& id) {
  return Guard("get anchor " + id, [&]() -> Result<AnchorRecord> {
    std::optional<AnchorRecord> r = LoadAnchor(id);
    if (!r) return NoAnchor(id);
    return std::move(*r);
  });
}

Result<std::vector<AnchorRecord>> Store::ListAnchors() {
  return Guard("list anchors", [&]() -> Result<std::vector<AnchorRecord>> {
    std::vector<AnchorRecord> out;
    auto s = db_->Prepare(std::string(kSelectAnchor) + " ORDER BY id");
    while (s->Step()) out.push_back(ReadAnchor(*s));
    return out;
  });
}

Result<std::vector<AnchorHistoryEntry>> Store::AnchorHistory(const std::string& id) {
  return Guard("anchor history " + id, [&]() -> Result<std::vector<AnchorHistoryEntry>> {
    std::vector<AnchorHistoryEntry> out;
    auto s = db_->Prepare(
        "SELECT seq, anchor_id, action, who, at_ms, changes_json FROM anchor_history"
        " WHERE anchor_id = ?1 ORDER BY seq");
    s->Bind(1, id);
    while (s->Step()) {
      AnchorHistoryEntry e;
      e.seq = s->Int(0);
      e.anchor_id = s->Text(1);
      const std::string action = s->Text(2);
      e.action = action == "create"   ? HistoryAction::kCreate
                 : action == "delete" ? HistoryAction::kDelete
                                      : HistoryAction::kUpdate;
      e.who = s->Text(3);
      e.at_ms = s->Int(4);
      e.changes_json = s->Text(5);
      out.push_back(std::move(e));
    }
    return out;
  });
}

Result<SurveyImportReport> Store::ImportSurvey(std::span<const SurveyRow> rows,
                                                    SurveyImportMode mode, const std::string& who,
                                                    const std::string& method) {
  (void)mode;  // kAddMissingOnly is the only mode
  std::map<std::string, int> line_of_id;
  std::map<uint64_t, int> line_of_device;
  for (const SurveyRow& row : rows) {
    const std::string where = "line " + std::to_string(row.line) + ": ";
    AnchorFields f;
    f.id = row.id;
    f.x_m = row.x_m;
    f.y_m = row.y_m;
    f.z_m = row.z_m;
    f.antenna_delay_ticks = row.antenna_delay_ticks.value_or(kDefaultAntennaDelayTicks);
    if (Status s = ValidateAnchorFields(f); !s.ok()) {
      return Status(s.code(), where + s.message());
    }
    if (auto [it, fresh] = line_of_id.try_emplace(row.id, row.line); !fresh) {
      return Status(StatusCode::kInvalidArgument, where + "anchor " + row.id +
                                                           " appears twice (first on line " +
                                                           std::to_string(it->second) + ")");
    }
    if (row.device_id) {
      if (auto [it, fresh] = line_of_device.try_emplace(*row.device_id, row.line); !fresh) {
        return Status(StatusCode::kInvalidArgument,
                           where + "device " + DeviceIdText(*row.device_id) +
                               " appears twice (first on line " + std::to_string(it->second) + ")");
      }
    }
  }
  return Guard("import survey", [&]() -> Result<SurveyImportReport> {
    SurveyImportReport report;
    Transaction txn(*db_, Durability::kFull);
    const int64_t now = Now();
    for (const SurveyRow& row : rows) {
      if (LoadAnchor(row.id)) {
        report.kept_existing.push_back(row.id);
        continue;
      }
      AnchorFields f;
      f.id = row.id;
      f.x_m = row.x_m;
      f.y_m = row.y_m;
      f.z_m = row.z_m;
      f.antenna_delay_ticks = row.antenna_delay_ticks.value_or(kDefaultAntennaDelayTicks);
      f.device_id = row.device_id;
      f.surveyed_at_ms = now;
      f.method = method;
      if (Status s = CheckReferences(*db_, f); !s.ok()) {
        return Status(s.code(), "line " + std::to_string(row.line) + ": " + s.message());
      }
      InsertAnchor(f, who, now);
      report.added.push_back(row.id);
    }
    txn.Commit();
    return report;
  });
}

}  // namespace uwb
