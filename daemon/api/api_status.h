// Status mapping of the API edge, the only place where a uwb::Status becomes a gRPC status (ToGrpc,
// GrpcCodeOf) and a gRPC status an HTTP status (HttpStatusOf). Everything behind the API returns
// uwb::Status / uwb::Result<T> (docs/conventions.md, "Errors").
// Thread-safety: pure functions.
#pragma once

#include <grpcpp/support/status.h>

#include <string>

#include "core/common/status.h"

namespace uwb {

grpc::StatusCode GrpcCodeOf(StatusCode code);
// The code mapped by GrpcCodeOf, the message as is.
grpc::Status ToGrpc(const Status& s);
// INVALID_ARGUMENT "<field>: <problem>".
grpc::Status InvalidField(const std::string& field, const std::string& problem);
// DEADLINE_EXCEEDED/UNAVAILABLE for a store or gateway call that did not answer in time.
grpc::Status BackendTimeout(const std::string& what);

// HTTP status of a gRPC code (google.rpc / grpc-gateway convention), e.g. NOT_FOUND -> 404.
unsigned HttpStatusOf(grpc::StatusCode code);
// Upper-case name, e.g. "NOT_FOUND".
const char* GrpcCodeName(grpc::StatusCode code);

}  // namespace uwb
