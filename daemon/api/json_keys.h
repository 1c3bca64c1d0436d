// Duplicate member names in client JSON (issue 9: `{"x_m": 1, "x_m": 2}` was accepted, the last
// one winning). Used by BindRequest (rest_binding.h) on every REST body; needs no server.
// Thread-safety: reentrant.
#pragma once

#include <google/protobuf/descriptor.h>

#include <string>
#include <string_view>

namespace uwb {

// True with *where = the member's path (e.g. "anchors[1].x_m") when some object of the JSON text
// `json` has the same member name twice (names compared after unescaping). With `type` (the
// message the JSON is parsed into) the members of message objects, nested ones included, are
// compared by field, so a proto name and the JSON name of the same field ("device_id",
// "deviceId") count as one key. False when there is none, and also for malformed JSON (left to the
// JSON parser to report). Iterative; nesting deeper than 1000 levels counts as malformed.
bool FindDuplicateJsonKey(std::string_view json, std::string* where,
                          const google::protobuf::Descriptor* type = nullptr);

}  // namespace uwb
