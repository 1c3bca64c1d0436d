// Helpers shared by the service implementations (not part of the API): store calls with a timeout
// and record <-> message conversions. Thread-safety: reentrant.
#pragma once

#include <grpcpp/grpcpp.h>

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

}  // namespace uwb::api_util

// Returns the status from the enclosing function unless OK.
#define UWB_API_RETURN_IF_ERROR(expr)      \
  do {                                     \
    ::grpc::Status _st = (expr);           \
    if (!_st.ok()) return _st;             \
  } while (false)
