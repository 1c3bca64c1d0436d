// Board ids on the public surfaces (issue 10: the REST API showed them as decimal strings, the logs,
// dashboard and survey as hex). One form everywhere: "0x" + 16 lower-case hex digits
// ("0xdeca000000000001"). gRPC keeps them uint64; the fields that hold one are marked
// [(uwb.v1.api.board_id) = true] in proto/uwb/v1 (common.proto), and the JSON mapping (REST, the
// WebSocket stream, uwbctl --json) prints those in hex. Input (REST paths, queries, bodies, uwbctl
// arguments) takes that form, any case and 1..16 digits, or decimal.
// Used by daemon/api (rest_binding.h) and sdk/uwbctl. Thread-safety: reentrant.
#pragma once

#include "core/common/status.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include <cstdint>
#include <string>
#include <string_view>

namespace uwb {

// "0x" + 16 lower-case hex digits.
std::string BoardIdText(uint64_t id);
// Decimal (0 .. 2^64-1) or "0x"/"0X" + 1..16 hex digits of either case; false for anything else.
bool ParseBoardId(std::string_view text, uint64_t* id);
// What ParseBoardId accepts, for error messages.
inline constexpr const char* kBoardIdForms = "a board id (0x and 1..16 hex digits, or decimal)";

// The field is marked [(uwb.v1.api.board_id) = true].
bool IsBoardIdField(const google::protobuf::FieldDescriptor* field);

// JSON of `msg` as the REST mapping prints it: proto field names, defaults printed, board ids in hex.
std::string ApiMessageToJson(const google::protobuf::Message& msg);

// Client JSON for a message of type `type`, with board-id members in hex made decimal (what the
// protobuf JSON parser takes); `json` unchanged when there is none, or when the text does not
// parse (left to the protobuf parser to report). kInvalidArgument "<member path>: ..." for a
// board-id member that is a string but no board id.
Result<std::string> BoardIdsToDecimal(std::string_view json, const google::protobuf::Descriptor* type);

// The OpenAPI (swagger 2.0) text protoc-gen-swagger made from proto/uwb/v1, with every board-id
// property and path/query parameter described as such (format "board-id", a pattern accepting both
// input forms, example "0xdeca000000000001") instead of "uint64". The text unchanged if it does not
// parse.
std::string BoardIdOpenApi(std::string_view swagger);

}  // namespace uwb
