// Helpers shared by the service implementations (not part of the API): store calls with a timeout
// and record <-> message conversions. Thread-safety: reentrant.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <optional>
#include <string>
#include <utility>

#include "daemon/api/api_services.h"
#include "daemon/api/api_status.h"

namespace uwb::api_util {

// Runs f(Store&) -> Result<T> / Status on the store thread; UNAVAILABLE on timeout.
template <typename R, typename F>
std::pair<grpc::Status, std::optional<R>> Call(const ApiDeps& d, const std::string& what, F f) {
  std::optional<R> r = RunOnStore<R>(*d.store, d.timeout, std::move(f));
  if (!r) return {BackendTimeout(what), std::nullopt};
  return {grpc::Status::OK, std::move(r)};
}

// Waits for a GatewayControl future.
grpc::Status WaitGateway(const ApiDeps& d, std::future<Result<ControlReply>> f, const std::string& what,
                         int64_t* revision);

// The loop of a server-streaming Watch call over a hub subscription, shared by every Watch method:
// it ends with UNAVAILABLE when uwbd stops (`stopping`) or the subscription closes
// (`closed_message`), with the Authorize status when the call's token is revoked (checked again
// whenever the token set changes, at most one Pop timeout late), and with OK when the client
// cancels or `deliver` says the client is gone. pop(timeout) -> bool waits for the next item;
// closed() -> bool says the subscription ended; deliver() -> bool handles the popped item (false:
// the write failed). Runs on the calling gRPC thread.
template <typename Pop, typename Closed, typename Deliver>
grpc::Status RunWatchLoop(const ApiDeps& d, grpc::ServerContext* ctx, const std::atomic<bool>& stopping,
                          const char* closed_message, Pop pop, Closed closed, Deliver deliver) {
  uint64_t token_generation = d.tokens->generation();
  while (!ctx->IsCancelled()) {
    if (stopping.load()) return grpc::Status(grpc::StatusCode::UNAVAILABLE, "uwbd is shutting down");
    if (const uint64_t g = d.tokens->generation(); g != token_generation) {
      token_generation = g;
      if (grpc::Status st = Authorize(d, ctx, ApiRole::kViewer, nullptr); !st.ok()) return st;
    }
    if (!pop(std::chrono::milliseconds(200))) {
      if (closed()) return grpc::Status(grpc::StatusCode::UNAVAILABLE, closed_message);
      continue;
    }
    if (!deliver()) break;  // client gone
  }
  return grpc::Status::OK;
}

}  // namespace uwb::api_util

// Returns the status from the enclosing function unless OK.
#define UWB_API_RETURN_IF_ERROR(expr)      \
  do {                                     \
    ::grpc::Status _st = (expr);           \
    if (!_st.ok()) return _st;             \
  } while (false)
