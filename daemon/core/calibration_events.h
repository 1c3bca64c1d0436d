// CalibrationEvents: turns the calibration run's state changes into hub events (topic
// "calibration"), so streams and the MQTT publisher (<prefix>/events) see every run start, the
// collecting and solving phases, its result and its acceptance (issue 13 + 16).
//
// GatewayCore calls Observe() after every step that may change the run (each tick); an event is
// published when the run, its state or its accepted revision differs from the last one published.
// Payload (JSON): {"run_id":17,"state":"done","config_revision":42,"accepted_revision":0,
//                  "complete":true,"message":"..."}; `complete` only once done.
// Thread-safety: the core's thread only. The hub must outlive this object.
#pragma once

#include <cstdint>
#include <string>

#include "daemon/core/calibration_run.h"

namespace uwb {

class PositionHub;

inline constexpr const char* kCalibrationTopic = "calibration";

class CalibrationEvents {
 public:
  explicit CalibrationEvents(PositionHub& hub) : hub_(hub) {}

  // `run` may be null (no run yet). `now_ns` is the core's monotonic time.
  void Observe(const CalibrationRun* run, int64_t now_ns);

  // The JSON of one event (also what Observe publishes).
  static std::string EventJson(const CalibrationRun& run, int64_t now_ns);

 private:
  PositionHub& hub_;
  uint32_t run_id_ = 0;
  CalibrationState state_ = CalibrationState::kPlanned;
  int64_t accepted_revision_ = -1;
};

}  // namespace uwb
