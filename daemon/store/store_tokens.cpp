// Store: API access tokens (table api_tokens, migration 4).
#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"

namespace uwb {

using store_internal::Guard;

Status Store::AddApiToken(const ApiTokenRecord& t) {
  if (t.id.empty() || t.secret_hash.empty()) return {StatusCode::kInvalidArgument, "token id and hash are required"};
  if (t.role != "viewer" && t.role != "operator" && t.role != "admin") {
    return {StatusCode::kInvalidArgument, "token role must be viewer, operator or admin, not \"" + t.role + "\""};
  }
  return Guard("add api token " + t.id, [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    {
      auto q = db_->Prepare("SELECT 1 FROM api_tokens WHERE id = ?1");
      q->Bind(1, t.id);
      if (q->Step()) return {StatusCode::kAlreadyExists, "token " + t.id + " already exists"};
    }
    auto s = db_->Prepare(
        "INSERT INTO api_tokens(id, name, role, secret_hash, created_at_ms, created_by, last_used_ms)"
        " VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7)");
    s->Bind(1, t.id);
    s->Bind(2, t.name);
    s->Bind(3, t.role);
    s->BindBlob(4, t.secret_hash);
    s->Bind(5, t.created_at_ms != 0 ? t.created_at_ms : Now());
    s->Bind(6, t.created_by);
    s->Bind(7, t.last_used_ms);
    s->Run();
    txn.Commit();
    return Status::Ok();
  });
}

Result<std::vector<ApiTokenRecord>> Store::ListApiTokens() {
  return Guard("list api tokens", [&]() -> Result<std::vector<ApiTokenRecord>> {
    auto s = db_->Prepare(
        "SELECT id, name, role, secret_hash, created_at_ms, created_by, last_used_ms FROM api_tokens ORDER BY id");
    std::vector<ApiTokenRecord> out;
    while (s->Step()) {
      ApiTokenRecord t;
      t.id = s->Text(0);
      t.name = s->Text(1);
      t.role = s->Text(2);
      t.secret_hash = s->Blob(3);
      t.created_at_ms = s->Int(4);
      t.created_by = s->Text(5);
      t.last_used_ms = s->OptInt(6);
      out.push_back(std::move(t));
    }
    return out;
  });
}

Status Store::DeleteApiToken(const std::string& id) {
  return Guard("delete api token " + id, [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare("DELETE FROM api_tokens WHERE id = ?1");
    s->Bind(1, id);
    s->Run();
    if (db_->Changes() == 0) return {StatusCode::kNotFound, "no token " + id};
    txn.Commit();
    return Status::Ok();
  });
}

Status Store::TouchApiToken(const std::string& id, int64_t used_at_ms) {
  return TouchApiTokens({ApiTokenUse{id, used_at_ms}});
}

Status Store::TouchApiTokens(const std::vector<ApiTokenUse>& uses) {
  if (uses.empty()) return Status::Ok();
  return Guard("touch " + std::to_string(uses.size()) + " api token(s)", [&]() -> Status {
    Transaction txn(*db_, Durability::kNormal);
    auto s = db_->Prepare(
        "UPDATE api_tokens SET last_used_ms = ?2 WHERE id = ?1 AND (last_used_ms IS NULL OR last_used_ms < ?2)");
    for (const ApiTokenUse& u : uses) {
      s->Bind(1, u.id);
      s->Bind(2, u.used_at_ms);
      s->Run();
      s->Reset();
    }
    txn.Commit();
    return Status::Ok();
  });
}

}  // namespace uwb
