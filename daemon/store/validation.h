// Input checks shared by the Store and the survey CSV parser. Each returns OK or kInvalidArgument
// with a message naming the field and the offending value. Thread-safety: pure functions.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/common/status.h"
#include "daemon/store/store_types.h"

namespace uwb {

// 1..kMaxAnchorIdLength characters from [A-Za-z0-9_.:-].
Status ValidateAnchorId(std::string_view id);
// `value` must be finite; `field` names it in the message ("x_m").
Status ValidateFinite(std::string_view field, double value);
// The anchor limits every board enforces (core/geometry/anchor_limits.h: finite, |v| <= 10 km;
// antenna delay <= 65535). `field` names the value in the message, e.g.
//   x_m: beyond 10 km (|value| <= 10000 m), got 1e+308
Status ValidateAnchorCoordinate(std::string_view field, double value_m);
Status ValidateAntennaDelay(std::string_view field, uint64_t ticks);
// Id, coordinates and antenna delay of an anchor ("anchor A1: x_m: beyond 10 km ...").
Status ValidateAnchorFields(const AnchorFields& fields);
Status ValidatePosition(const PositionRecord& sample);
// Quotes and truncates a user-supplied value for an error message.
std::string QuoteForMessage(std::string_view value);
// Shortest text that reads back to `v` ("1e+308", "0.25", "nan", "inf").
std::string NumberForMessage(double v);

}  // namespace uwb
