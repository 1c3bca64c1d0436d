#include "daemon/core/calibration_events.h"

#include <nlohmann/json.hpp>

#include "daemon/hub/position_hub.h"

namespace uwb {

std::string CalibrationEvents::EventJson(const CalibrationRun& run, int64_t now_ns) {
  const CalibrationProgress p = run.Progress(now_ns);
  nlohmann::json j{{"run_id", run.run_id()},
                   {"state", CalibrationStateName(run.state())},
                   {"config_revision", p.config_revision},
                   {"accepted_revision", run.result().accepted_revision},
                   {"message", p.message}};
  if (run.state() == CalibrationState::kDone) j["complete"] = run.result().complete;
  return j.dump();
}

void CalibrationEvents::Observe(const CalibrationRun* run, int64_t now_ns) {
  if (run == nullptr) return;
  const int64_t accepted = run->result().accepted_revision;
  if (run->run_id() == run_id_ && run->state() == state_ && accepted == accepted_revision_) return;
  run_id_ = run->run_id();
  state_ = run->state();
  accepted_revision_ = accepted;
  hub_.PublishEvent(HubEvent{kCalibrationTopic, EventJson(*run, now_ns)});
}

}  // namespace uwb
