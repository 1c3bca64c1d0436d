// TokensService: create, list and revoke API tokens (admin only). Every creation and revocation
// is logged (info): which token, by whom.
#include <spdlog/spdlog.h>

#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"

namespace uwb {

using api_util::Call;

namespace {

api::TokenRole ToProto(const std::string& role) {
  if (role == "admin") return api::TOKEN_ROLE_ADMIN;
  if (role == "operator") return api::TOKEN_ROLE_OPERATOR;
  return api::TOKEN_ROLE_VIEWER;
}

void ToProto(const ApiTokenRecord& t, api::Token* out) {
  out->set_id(t.id);
  out->set_name(t.name);
  out->set_role(ToProto(t.role));
  out->set_created_at_ms(t.created_at_ms);
  out->set_created_by(t.created_by);
  out->set_last_used_ms(t.last_used_ms.value_or(0));
}

// For log lines: control characters of client-chosen text (token names) as '?'.
std::string LogSafe(std::string s) {
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  }
  return s;
}

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

grpc::Status TokensServiceImpl::CreateToken(grpc::ServerContext* ctx, const api::CreateTokenRequest* req,
                                            api::CreateTokenResponse* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kAdmin, &who));
  if (req->name().empty() || req->name().size() > 64) return InvalidField("name", "1..64 characters required");
  ApiRole role;
  switch (req->role()) {
    case api::TOKEN_ROLE_VIEWER: role = ApiRole::kViewer; break;
    case api::TOKEN_ROLE_OPERATOR: role = ApiRole::kOperator; break;
    case api::TOKEN_ROLE_ADMIN: role = ApiRole::kAdmin; break;
    default: return InvalidField("role", "required: TOKEN_ROLE_VIEWER, TOKEN_ROLE_OPERATOR or TOKEN_ROLE_ADMIN");
  }
  NewToken t = GenerateToken(req->name(), role, who, NowMs());
  const ApiTokenRecord rec = t.record;
  auto [st, r] = Call<Status>(d_, "create token", [rec](Store& s) { return s.AddApiToken(rec); });
  UWB_API_RETURN_IF_ERROR(st);
  UWB_API_RETURN_IF_ERROR(ToGrpc(*r));
  d_.tokens->Add(rec);
  spdlog::info("api: created token {} (name '{}', role {}) by {}", rec.id, LogSafe(rec.name), rec.role, LogSafe(who));
  ToProto(rec, out->mutable_token());
  out->set_secret(t.secret);
  return grpc::Status::OK;
}

grpc::Status TokensServiceImpl::ListTokens(grpc::ServerContext* ctx, const api::ListTokensRequest*,
                                           api::ListTokensResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kAdmin, nullptr));
  auto [st, r] =
      Call<Result<std::vector<ApiTokenRecord>>>(d_, "list tokens", [](Store& s) { return s.ListApiTokens(); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const auto& t : r->value()) ToProto(t, out->add_tokens());
  return grpc::Status::OK;
}

grpc::Status TokensServiceImpl::RevokeToken(grpc::ServerContext* ctx, const api::RevokeTokenRequest* req,
                                            google::protobuf::Empty*) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kAdmin, &who));
  if (req->id().empty()) return InvalidField("id", "required");
  const std::string id = req->id();
  auto [st, r] = Call<Status>(d_, "revoke token", [id](Store& s) { return s.DeleteApiToken(id); });
  UWB_API_RETURN_IF_ERROR(st);
  UWB_API_RETURN_IF_ERROR(ToGrpc(*r));
  d_.tokens->Remove(id);
  spdlog::info("api: revoked token {} by {}", LogSafe(id), LogSafe(who));
  return grpc::Status::OK;
}

}  // namespace uwb
