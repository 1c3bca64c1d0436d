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
// Site bounds as the boards will take them: 0 or 3..16 vertices, every value finite and within
// 10 km, SiteBounds::Validate passing on the values and on the values rounded to float (ConfigPush
// carries floats). Messages name the field, e.g. "site.bounds.floor: edges cross each other",
// "site.bounds.floor[3].x_m: not a finite number, got nan", "site.bounds.z_min_m: above z_max_m".
Status ValidateSiteBounds(const SiteBounds& bounds);
// Quotes and truncates a user-supplied value for an error message.
std::string QuoteForMessage(std::string_view value);
// Shortest text that reads back to `v` ("1e+308", "0.25", "nan", "inf").
std::string NumberForMessage(double v);

}  // namespace uwb
