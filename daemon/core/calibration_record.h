// The stored form of a calibration run (issue 13; store table calibration_runs, migration 11):
// CalibrationRun <-> CalibrationRunRecord. The options, the run's anchors (the survey it started
// from), its progress and, once done, the whole result (every anchor's proposal, flags, accepted)
// go into JSON texts the store keeps opaque; a record read back gives a CalibrationRun in its
// stored state, which the API serves and AcceptCalibration accepts as it would the live run.
// A run stored unfinished (uwbd stopped during it) is read back as kFailed with
// kRestartedDuringRunMessage.
// Thread-safety: plain functions.
#pragma once

#include <cstdint>
#include <memory>

#include "core/common/status.h"
#include "daemon/core/calibration_run.h"
#include "daemon/store/store_types.h"

namespace uwb {

inline constexpr const char* kRestartedDuringRunMessage =
    "uwbd restarted during the run; the normal schedule was restored";

// `now_mono_ns`: the core clock (an unfinished run's progress); `now_wall_ms`: the finish time written when the run is finished and has none yet (the run keeps it).
CalibrationRunRecord ToRecord(CalibrationRun& run, int64_t now_mono_ns, int64_t now_wall_ms);
// kDataLoss naming the run and the field when the JSON is not what ToRecord writes.
Result<std::unique_ptr<CalibrationRun>> FromRecord(const CalibrationRunRecord& record);

}  // namespace uwb
