// Authorize() and the small helpers of api_util.h.
#include <grpcpp/grpcpp.h>

#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"

namespace uwb {

grpc::Status Authorize(const ApiDeps& deps, const grpc::ServerContext* ctx, ApiRole need, std::string* who) {
  const auto& md = ctx->client_metadata();
  auto it = md.find("authorization");
  if (it == md.end()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "missing bearer token (metadata \"authorization: Bearer <token>\")");
  }
  return AuthorizeBearer(deps, std::string_view(it->second.data(), it->second.size()), need, who);
}

grpc::Status AuthorizeBearer(const ApiDeps& deps, std::string_view value, ApiRole need, std::string* who) {
  const std::string_view token = BearerToken(value);
  if (token.empty()) return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "authorization is not \"Bearer <token>\"");
  const std::optional<TokenIdentity> id = deps.tokens->Verify(token);
  if (!id) return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "unknown or revoked token");
  if (deps.token_uses != nullptr) deps.token_uses->Note(id->id);
  if (static_cast<int>(id->role) < static_cast<int>(need)) {
    return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                        std::string("this call needs the ") + ApiRoleName(need) + " role; token " + id->id +
                            " is " + ApiRoleName(id->role));
  }
  if (who != nullptr) *who = "token:" + id->id + "(" + id->name + ")";
  return grpc::Status::OK;
}

namespace api_util {

grpc::Status WaitGateway(const ApiDeps& d, std::future<Result<ControlReply>> f, const std::string& what,
                         int64_t* revision) {
  if (f.wait_for(d.timeout) != std::future_status::ready) return BackendTimeout(what);
  const Result<ControlReply> r = f.get();
  if (!r.ok()) return ToGrpc(r.status());
  if (revision != nullptr) *revision = r->revision;
  return grpc::Status::OK;
}

}  // namespace api_util
}  // namespace uwb
