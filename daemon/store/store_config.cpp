// Store: config revisions and settings.
#include <nlohmann/json.hpp>

#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"

namespace uwb {

using store_internal::Guard;

namespace {

constexpr const char* kSelectRevision =
    "SELECT revision, created_at_ms, who, config, summary_json, reason FROM config_revisions";

ConfigRevision ReadRevision(const Statement& s) {
  ConfigRevision r;
  r.revision = s.Int(0);
  r.created_at_ms = s.Int(1);
  r.who = s.Text(2);
  r.config = s.Blob(3);
  r.summary_json = s.Text(4);
  r.reason = s.Text(5);
  return r;
}

Status CheckJson(const std::string& field, const std::string& text) {
  if (nlohmann::json::accept(text)) return Status::Ok();
  return {StatusCode::kInvalidArgument, field + " is not valid JSON"};
}

}  // namespace

Result<int64_t> Store::CreateConfigRevision(std::span<const uint8_t> config,
                                                 const std::string& summary_json,
                                                 const std::string& who,
                                                 const std::string& reason) {
  if (Status s = CheckJson("config summary_json", summary_json); !s.ok()) return s;
  return Guard("create config revision", [&]() -> Result<int64_t> {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare(
        "INSERT INTO config_revisions(created_at_ms, who, config, summary_json, reason)"
        " VALUES(?1, ?2, ?3, ?4, ?5)");
    s->Bind(1, Now());
    s->Bind(2, who);
    s->BindBlob(3, config);
    s->Bind(4, summary_json);
    s->Bind(5, reason);
    s->Run();
    const int64_t revision = db_->LastInsertRowid();
    txn.Commit();
    return revision;
  });
}

Result<ConfigRevision> Store::LatestConfigRevision() {
  return Guard("latest config revision", [&]() -> Result<ConfigRevision> {
    auto s = db_->Prepare(std::string(kSelectRevision) + " ORDER BY revision DESC LIMIT 1");
    if (!s->Step()) return Status(StatusCode::kNotFound, "no config revision yet");
    return ReadRevision(*s);
  });
}

Result<ConfigRevision> Store::GetConfigRevision(int64_t revision) {
  return Guard("get config revision", [&]() -> Result<ConfigRevision> {
    auto s = db_->Prepare(std::string(kSelectRevision) + " WHERE revision = ?1");
    s->Bind(1, revision);
    if (!s->Step()) {
      return Status(StatusCode::kNotFound,
                         "config revision " + std::to_string(revision) + " not found");
    }
    return ReadRevision(*s);
  });
}

Status Store::SetSetting(const std::string& key, const std::string& value_json,
                              const std::string& who) {
  if (key.empty()) return {StatusCode::kInvalidArgument, "setting key is empty"};
  if (Status s = CheckJson("setting " + key + " value_json", value_json); !s.ok()) return s;
  return Guard("set setting " + key, [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare(
        "INSERT INTO settings(key, value_json, updated_at_ms, who) VALUES(?1, ?2, ?3, ?4)"
        " ON CONFLICT(key) DO UPDATE SET value_json = excluded.value_json,"
        " updated_at_ms = excluded.updated_at_ms, who = excluded.who");
    s->Bind(1, key);
    s->Bind(2, value_json);
    s->Bind(3, Now());
    s->Bind(4, who);
    s->Run();
    txn.Commit();
    return Status::Ok();
  });
}

Result<SettingRecord> Store::GetSetting(const std::string& key) {
  return Guard("get setting " + key, [&]() -> Result<SettingRecord> {
    auto s = db_->Prepare("SELECT key, value_json, updated_at_ms, who FROM settings WHERE key = ?1");
    s->Bind(1, key);
    if (!s->Step()) return Status(StatusCode::kNotFound, "setting " + key + " not found");
    return SettingRecord{s->Text(0), s->Text(1), s->Int(2), s->Text(3)};
  });
}

Result<std::vector<SettingRecord>> Store::ListSettings() {
  return Guard("list settings", [&]() -> Result<std::vector<SettingRecord>> {
    std::vector<SettingRecord> out;
    auto s = db_->Prepare("SELECT key, value_json, updated_at_ms, who FROM settings ORDER BY key");
    while (s->Step()) out.push_back({s->Text(0), s->Text(1), s->Int(2), s->Text(3)});
    return out;
  });
}

}  // namespace uwb
