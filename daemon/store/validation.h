// Input checks shared by the Store and the survey CSV parser. Each returns OK or kInvalidArgument
// with a message naming the field and the offending value. Thread-safety: pure functions.
#pragma once

#include <string_view>

#include "daemon/store/store_status.h"
#include "daemon/store/store_types.h"

namespace uwb {

// 1..kMaxAnchorIdLength characters from [A-Za-z0-9_.:-].
StoreStatus ValidateAnchorId(std::string_view id);
// `value` must be finite; `field` names it in the message ("x_m").
StoreStatus ValidateFinite(std::string_view field, double value);
// Id and coordinates of an anchor.
StoreStatus ValidateAnchorFields(const AnchorFields& fields);
StoreStatus ValidatePosition(const PositionRecord& sample);
// Quotes and truncates a user-supplied value for an error message.
std::string QuoteForMessage(std::string_view value);

}  // namespace uwb
