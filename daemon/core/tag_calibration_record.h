// The stored form of a tag calibration (issue 13; store table tag_calibrations, migration 12):
// TagCalibration <-> TagCalibrationRecord. The point, who, times, state, message, the register it
// started from and the acceptance are columns; the anchors it ranged with, its progress counts and,
// once done, the solver's result (delay error, sigma, proposal, per-anchor residuals, the
// consistency test) go into result_json. A record read back gives a TagCalibration in its stored
// state, which the API serves and AcceptTagCalibration accepts as it would the live one. One stored
// while collecting (uwbd stopped during it) reads back kFailed with kRestartedDuringTagCalibration.
// Thread-safety: plain functions.
#pragma once

#include <cstdint>
#include <memory>

#include "core/common/status.h"
#include "daemon/core/tag_calibration.h"
#include "daemon/store/store_types.h"

namespace uwb {

inline constexpr const char* kRestartedDuringTagCalibration =
    "uwbd restarted while the tag's ranges were collected; calibrate again";

// `now_mono_ns`: the core clock (the elapsed time of one still collecting).
TagCalibrationRecord ToRecord(const TagCalibration& t, int64_t now_mono_ns);
// kDataLoss naming the calibration and the field when the record is not what ToRecord writes.
Result<std::unique_ptr<TagCalibration>> FromRecord(const TagCalibrationRecord& record);

}  // namespace uwb
