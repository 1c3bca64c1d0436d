// DeviceOtaTable: each board's latest OtaStatus (see device_ota_table.h).
#include "daemon/ota/device_ota_table.h"

#include <algorithm>
#include <string_view>

namespace uwb {

const char* OtaStateShortName(v1::OtaState s) {
  switch (s) {
    case v1::OTA_STATE_IDLE: return "idle";
    case v1::OTA_STATE_DOWNLOADING: return "downloading";
    case v1::OTA_STATE_VERIFYING: return "verifying";
    case v1::OTA_STATE_READY: return "ready";
    case v1::OTA_STATE_APPLIED: return "applied";
    case v1::OTA_STATE_FAILED: return "failed";
    case v1::OTA_STATE_TRIAL: return "trial";
    case v1::OTA_STATE_ROLLED_BACK: return "rolled_back";
    default: return "unspecified";
  }
}

std::string OtaErrorShortName(v1::OtaError e) {
  if (e == v1::OTA_ERROR_NONE) return "";
  if (!v1::OtaError_IsValid(e)) return std::to_string(static_cast<int>(e));
  constexpr std::string_view kPrefix = "OTA_ERROR_";
  const std::string& name = v1::OtaError_Name(e);
  return name.compare(0, kPrefix.size(), kPrefix) == 0 ? name.substr(kPrefix.size()) : name;
}

int OtaProgressPercent(const DeviceOtaStatus& s) {
  if (s.image_size_bytes == 0) return -1;
  const uint64_t held = std::min<uint64_t>(s.bytes_received, s.image_size_bytes);
  return static_cast<int>(held * 100 / s.image_size_bytes);
}

const DeviceOtaStatus& DeviceOtaTable::Apply(uint64_t device_id, const v1::OtaStatus& status,
                                             uint32_t image_size_bytes, int64_t wall_ms) {
  DeviceOtaStatus& e = entries_[device_id];
  e.state = status.state();
  e.image_id = status.image_id();
  e.image_version = status.image_version();
  e.bytes_received = status.bytes_received();
  e.image_size_bytes = image_size_bytes;
  e.error = status.error();
  e.error_detail = status.error_detail();
  e.running_version = status.running_version();
  e.updated_ms = wall_ms;
  if (listener_) listener_(device_id, e);
  return e;
}

const DeviceOtaStatus* DeviceOtaTable::Find(uint64_t device_id) const {
  const auto it = entries_.find(device_id);
  return it == entries_.end() ? nullptr : &it->second;
}

}  // namespace uwb
