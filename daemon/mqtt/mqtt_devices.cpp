#include "daemon/mqtt/mqtt_devices.h"

#include <nlohmann/json.hpp>

#include "daemon/mqtt/mqtt_device_ota.h"
#include "daemon/mqtt/mqtt_payload.h"

namespace uwb {

std::string DeviceStatusTopic(std::string_view prefix, uint64_t device_id) {
  return std::string(prefix) + "/devices/" + MqttBoardId(device_id) + "/status";
}

std::string DeviceStatusJson(const DeviceRecord& d, int64_t now_ms, std::string_view site,
                             const DeviceOtaStatus* ota) {
  nlohmann::json j{{"site", site}, {"device_id", MqttBoardId(d.device_id)}, {"state", DeviceStateName(d.state)}};
  j["online"] = d.last_seen_ms.has_value() && now_ms - *d.last_seen_ms <= kMqttOnlineWindowMs;
  if (d.last_seen_ms) j["last_seen"] = IsoUtcMs(*d.last_seen_ms * 1000000);
  if (d.role) j["role"] = DeviceRoleName(*d.role);
  if (!d.firmware_version.empty()) j["firmware"] = d.firmware_version;
  if (!d.hardware_revision.empty()) j["hardware"] = d.hardware_revision;
  if (d.acked_revision) j["config_revision"] = *d.acked_revision;
  if (d.last_config_result) j["config_result"] = *d.last_config_result == ConfigOutcome::kAccepted ? "accepted" : "refused";
  if (d.last_config_error && !d.last_config_error->empty()) j["config_error"] = *d.last_config_error;
  if (ota != nullptr) j["ota"] = DeviceOtaJson(*ota);
  return j.dump();
}

std::vector<std::string> DeviceEvents(const DeviceRecord& before, const DeviceRecord& after, int64_t now_ms,
                                      std::string_view site) {
  std::vector<std::string> out;
  const std::string id = MqttBoardId(after.device_id);
  const std::string time = IsoUtcMs(now_ms * 1000000);
  if (before.state != after.state && after.state != DeviceState::kPending) {
    nlohmann::json j{{"site", site}, {"type", after.state == DeviceState::kApproved ? "device_approved" : "device_rejected"},
                     {"device_id", id}, {"time", time}, {"from", DeviceStateName(before.state)}};
    if (after.role) j["role"] = DeviceRoleName(*after.role);
    out.push_back(j.dump());
  }
  if (after.last_result_revision && after.last_result_revision != before.last_result_revision) {
    nlohmann::json j{{"site", site}, {"type", "config_ack"}, {"device_id", id}, {"time", time},
                     {"revision", *after.last_result_revision}};
    if (after.last_config_result) {
      j["result"] = *after.last_config_result == ConfigOutcome::kAccepted ? "accepted" : "refused";
    }
    if (after.last_config_error && !after.last_config_error->empty()) j["error"] = *after.last_config_error;
    out.push_back(j.dump());
  }
  return out;
}

}  // namespace uwb
