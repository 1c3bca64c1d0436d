// PositionUpdate: one tag position as the gateway fans it out (gRPC and WebSocket streams, history).
//
// Frame: site frame, metres, z up. Time: `t_ns` is the gateway's time base for the estimate
// (CLOCK_REALTIME nanoseconds since the Unix epoch, so clients can show it). Covariances in m^2.
// Fixed size, no heap: a hub queue slot holds one by value (about 1.4 KiB).
// Thread-safety: plain value.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/common/scalar.h"
#include "core/estimation/tag_tracker.h"

namespace uwb {

// At most this many per-anchor records travel with one update; more are counted in
// `measurements_dropped`.
inline constexpr size_t kMaxUpdateMeasurements = 16;

struct PositionEstimate {
  bool valid = false;                          // false: no estimate (e.g. no fix yet)
  Vector3 position_m = Vector3::Zero();        // site frame, m
  Matrix3 covariance_m2 = Matrix3::Zero();     // position covariance, m^2
};

enum class CrossCheckState : uint8_t {
  kNoData = 0,   // one of the two estimates is missing or too old to compare
  kAgree,        // normalised discrepancy within the gate
  kDiverged,     // outside the gate since `diverged_since_ns`
};

// Short lower-case name: "no_data", "agree", "diverged". Never null.
const char* CrossCheckStateName(CrossCheckState s);

// The status of one range in the update, as the server estimator saw it.
struct AnchorMeasurementStatus {
  uint64_t anchor_device_id = 0;   // device id of the anchor board
  MeasurementStatus status;        // core record: result, innovation, test ratio, ...
};

struct PositionUpdate {
  uint64_t tag_device_id = 0;
  int64_t t_ns = 0;
  PositionEstimate server;          // the gateway's own EKF
  PositionEstimate tag;             // what the tag reported (its onboard EKF)
  double discrepancy_m = 0;         // |server - tag| in metres; 0 when either is invalid
  // Discrepancy normalised by both covariances: sqrt(d^T (P_server + P_tag)^-1 d) (dimensionless).
  double discrepancy_normalised = 0;
  CrossCheckState cross_check = CrossCheckState::kNoData;
  int64_t diverged_since_ns = 0;    // meaningful when cross_check == kDiverged
  // Issue 12 (daemon/core/tag_rates.h): the rate the scheduler asks of the tag (Hz, 0 = none) and
  // the valid server estimates per second it achieved over the last 5 s (Hz).
  double asked_rate_hz = 0;
  double achieved_rate_hz = 0;
  uint8_t measurement_count = 0;    // valid entries in `measurements`
  uint8_t measurements_dropped = 0; // records that did not fit
  std::array<AnchorMeasurementStatus, kMaxUpdateMeasurements> measurements{};

  // Appends a record if there is room, else counts it in measurements_dropped. Returns whether kept.
  bool AddMeasurement(const AnchorMeasurementStatus& m) {
    if (measurement_count < kMaxUpdateMeasurements) {
      measurements[measurement_count++] = m;
      return true;
    }
    if (measurements_dropped < UINT8_MAX) ++measurements_dropped;
    return false;
  }
};

}  // namespace uwb
