// omlox Location objects and the omlox WebSocket wrapper (omlox hub API v2; docs/omlox.md), made
// from the gateway's PositionUpdates. Pure functions; reentrant and thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "daemon/hub/position_update.h"

namespace uwb {

// The omlox WebSocket error codes.
enum class OmloxError : int {
  kUnknownEvent = 10000,
  kUnknownTopic = 10001,
  kSubscriptionFailed = 10002,
  kUnsubscribeFailed = 10003,
  kNotAuthorized = 10004,
  kInvalidPayload = 10005,
};

// A board id as an omlox provider_id: the EUI-64 upper-case and colon-separated,
// e.g. 0xdeca000000000001 -> "DE:CA:00:00:00:00:00:01".
std::string OmloxProviderId(uint64_t id);
// The inverse; also accepts lower case. Empty when `text` is not 8 colon-separated hex octets.
std::optional<uint64_t> ParseOmloxProviderId(std::string_view text);

// Whether `u` yields a Location (a valid server or tag estimate).
bool HasOmloxLocation(const PositionUpdate& u);
// The Location of `u` (server estimate when valid, else the tag's): position a GeoJSON Point
// [x, y, z] in the site frame (m), source = `zone_id`, provider_type "uwb", provider_id as above,
// timestamp_generated ISO 8601 UTC ms, crs "local", accuracy = Accuracy95m (95 % horizontal circle,
// m). REQUIRES HasOmloxLocation(u).
nlohmann::json OmloxLocation(const PositionUpdate& u, std::string_view zone_id);

// {"event":"error","code":<code>,"description":...} (plus topic / subscription_id when given).
std::string OmloxErrorMessage(OmloxError code, std::string_view description, std::string_view topic = {},
                              int subscription_id = 0);

}  // namespace uwb
