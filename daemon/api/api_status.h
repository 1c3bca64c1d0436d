// Status mapping of the API: store / gateway results -> gRPC status, gRPC status -> HTTP status.
// Thread-safety: pure functions.
#pragma once

#include <grpcpp/support/status.h>

#include <string>

#include "core/common/status.h"
#include "daemon/devices/gateway_control.h"
#include "daemon/store/store_status.h"

namespace uwb {

grpc::StatusCode GrpcCodeOf(StatusCode code);
grpc::Status ToGrpc(const StoreStatus& s);
grpc::Status ToGrpc(const ControlResult& r);
// INVALID_ARGUMENT "<field>: <problem>".
grpc::Status InvalidField(const std::string& field, const std::string& problem);
// DEADLINE_EXCEEDED/UNAVAILABLE for a store or gateway call that did not answer in time.
grpc::Status BackendTimeout(const std::string& what);

// HTTP status of a gRPC code (google.rpc / grpc-gateway convention), e.g. NOT_FOUND -> 404.
unsigned HttpStatusOf(grpc::StatusCode code);
// Upper-case name, e.g. "NOT_FOUND".
const char* GrpcCodeName(grpc::StatusCode code);

}  // namespace uwb
