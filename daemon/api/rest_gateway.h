// RestGateway: REST/JSON and WebSocket access to the gRPC services, derived at run time from the
// google.api.http annotations of their methods — no glue per route.
//
// For each method with an http rule the gateway parses the path template ("/v1/anchors/{id}",
// "/v1/devices/{id}:approve", "/v1/positions:watch") and registers it in the HttpRouter (rules that
// differ only in a literal or ":verb" share one router entry and are told apart here). A request is
// bound into the method's request message with the protobuf JSON mapping:
//   body    "*": the whole message from the JSON body; "<field>": that field; none: no body allowed
//   path    {field} values (percent-decoded) set scalar, enum or wrapper fields
//   query   every parameter not bound otherwise sets a field (repeated: repeat the parameter);
//           one naming a field the path or the body binds, or a non-repeated field twice, is a 400
//           (it must not override them: DELETE /v1/tokens/X?id=Y would have revoked Y);
//           unknown parameters, unknown JSON fields, bad JSON, duplicate JSON keys, text that is
//           not UTF-8 and wrong types are 400 naming them
// and then called through an in-process gRPC channel, so the gRPC service implementation, its
// authorization (the Authorization header travels as metadata) and its status codes are the same.
// Responses: 200 with the response message as JSON (proto field names, defaults printed); errors
// as {"code": <http status>, "message": "...", "grpc_code": "NOT_FOUND"} with the matching status
// (HttpStatusOf). Server-streaming methods are WebSocket endpoints (GET with Upgrade): the query
// binds the request, each streamed message is one JSON text frame; a stream that ends sends a close
// frame whose reason is the final status; browsers may pass ?access_token=<token> instead of the
// Authorization header on these routes.
// Ownership: the gateway must outlive the router's use of its routes and every WebSocket session
// holds a reference to the channel. Thread-safety: handlers may run on any thread and never block:
// unary routes are async HTTP routes; the in-process call (deadline `timeout`) completes on a gRPC
// thread, which posts the response back to the connection, so a slow store or gateway call holds up
// only its own request.
#pragma once

#include <google/protobuf/descriptor.h>
#include <grpcpp/channel.h>
#include <grpcpp/support/status.h>

#include "core/common/status.h"

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "daemon/http/http_router.h"

namespace uwb {

struct RestRoute;  // one parsed http rule (rest_gateway.cpp)

class RestGateway {
 public:
  RestGateway(std::shared_ptr<grpc::Channel> channel, std::chrono::milliseconds timeout);
  ~RestGateway();
  RestGateway(const RestGateway&) = delete;
  RestGateway& operator=(const RestGateway&) = delete;

  // Adds a route per http rule of every method of `services`. A route that the router already has
  // (same method and pattern, from another component) is skipped and named in *skipped.
  // kInvalidArgument for a rule the gateway cannot serve (e.g. an unknown field in the template).
  Status Register(const std::vector<const google::protobuf::ServiceDescriptor*>& services, HttpRouter* router,
                  std::vector<std::string>* skipped);
  // Closes every open WebSocket stream (at shutdown).
  void CloseStreams();
  size_t route_count() const { return routes_.size(); }
  size_t open_streams() const { return open_streams_->load(); }  // running stream calls

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::chrono::milliseconds timeout_;
  std::vector<std::shared_ptr<const RestRoute>> routes_;
  std::shared_ptr<std::atomic<size_t>> open_streams_;
  std::shared_ptr<std::atomic<bool>> closing_;
};

}  // namespace uwb

namespace uwb {
// An error response of the REST mapping: {"code": <http>, "message": ..., "grpc_code": ...}.
HttpResponse RestError(const HttpRequest& req, grpc::StatusCode code, std::string_view message);
}  // namespace uwb
