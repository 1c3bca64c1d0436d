#include "core/estimation/epoch_quality.h"

namespace uwb {

void EpochQuality::Add(const MeasurementStatus& status) {
  switch (status.result) {
    case MeasurementResult::kFused:
      ++fused;
      fused_test_ratio_sum += double(status.test_ratio);
      break;
    case MeasurementResult::kBuffered:
      break;
    case MeasurementResult::kRejectedGate:
    case MeasurementResult::kRejectedNlos:
    case MeasurementResult::kRejectedImplausible:
    case MeasurementResult::kRejectedStale:
    case MeasurementResult::kUnknownAnchor:
      ++rejected;
      break;
  }
  if (status.nlos_suspected || status.result == MeasurementResult::kRejectedNlos) ++nlos;
}

}  // namespace uwb
