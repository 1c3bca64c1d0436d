// The pieces of the REST mapping that need no server: http rule -> RestRoute, and binding a
// request's path, query and body into a protobuf message. Used by RestGateway; tested on its own.
// Thread-safety: a RestRoute is immutable after ParseRoute; the functions are reentrant.
#pragma once

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/common/status.h"
#include "daemon/http/http_router.h"

namespace uwb {

struct RestRoute {
  struct Segment {
    std::string literal;  // when `field` is empty
    std::string field;    // {field} (dotted path allowed)
  };
  HttpVerb verb = HttpVerb::get;
  std::string pattern;              // the template as written, e.g. "/v1/devices/{id}:approve"
  std::vector<Segment> segments;
  std::string custom_verb;          // "approve" of ":approve"; "" for none
  std::string body;                 // "", "*" or a field name
  const google::protobuf::MethodDescriptor* method = nullptr;
  std::string grpc_path;            // "/uwb.v1.api.DevicesService/ApproveDevice"
  bool streaming = false;           // server streaming: a WebSocket route

  // The pattern for HttpRouter: variables as {p0}, {p1}...; the verb stays on a literal last
  // segment and is dropped after a variable one (matched in Match()).
  std::string RouterPattern() const;
  // Path bindings of `path` (no query), or none when the path does not match (literals, verb).
  std::optional<std::vector<std::pair<std::string, std::string>>> Match(std::string_view path) const;
};

// Parses the google.api.http option of `method` (additional_bindings too). Empty when it has none.
// kInvalidArgument, naming the method, for a malformed template or a template/body field the input
// type lacks.
Status ParseRoutes(const google::protobuf::MethodDescriptor* method, std::vector<RestRoute>* out);

// The field of `d` named `name` by its proto name or, failing that, its JSON name; null if none.
const google::protobuf::FieldDescriptor* FindFieldByAnyName(const google::protobuf::Descriptor* d,
                                                           std::string_view name);

// Percent-decoding ('+' stays '+'); false for a malformed escape.
bool PercentDecode(std::string_view in, std::string* out);

// Sets `field_path` (dotted, proto or JSON names) of *msg from text. Scalars, enums (name or number),
// wrapper types; repeated fields get the value appended. kInvalidArgument naming the field (also
// for text that is not valid UTF-8 for a string field).
Status SetFieldFromText(google::protobuf::Message* msg, std::string_view field_path, std::string_view text);

// Binds a whole request into *msg (of route.method's input type): path bindings, the query string
// (everything after '?', may be empty) and the body. kInvalidArgument (400) saying what is wrong. `skip_query`
// names parameters that are not fields (e.g. access_token).
// As google.api.http prescribes, the query only fills fields that neither the path nor the body
// binds: a query parameter naming a path-bound field (by proto or JSON name, or a sub-field or
// parent of one), the body field, or any field when the body is "*", is an error; so is a
// non-repeated field given twice in the query. The body must be valid UTF-8 JSON whose objects
// have no member name twice (FindDuplicateJsonKey, json_keys.h).
Status BindRequest(const RestRoute& route, const std::vector<std::pair<std::string, std::string>>& path_bindings,
                   std::string_view query, std::string_view body, google::protobuf::Message* msg,
                   const std::vector<std::string>& skip_query = {});

// JSON of a message as the REST mapping prints it: proto field names, defaults printed, board ids
// as "0x" + 16 hex digits (board_id.h; path, query and body take them in hex or decimal).
std::string MessageToRestJson(const google::protobuf::Message& msg);

}  // namespace uwb
