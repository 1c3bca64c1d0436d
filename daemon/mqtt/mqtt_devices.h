// MQTT device status and device events (docs/mqtt.md): <prefix>/devices/<id>/status (retained) and
// the approval / config-ack events on <prefix>/events, from snapshots of the store's device records.
// Pure functions; reentrant and thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/ota/device_ota_table.h"
#include "daemon/store/store_types.h"

namespace uwb {

// A board counts as online when the gateway heard it within this long.
inline constexpr int64_t kMqttOnlineWindowMs = 30000;

std::string DeviceStatusTopic(std::string_view prefix, uint64_t device_id);
// {"site","device_id","online","last_seen","role","state","firmware","hardware","config_revision",
//  "config_result","config_error","ota"} (absent fields omitted; "ota" is DeviceOtaJson of `ota`,
// mqtt_device_ota.h, when not null). `now_ms`: Unix ms.
std::string DeviceStatusJson(const DeviceRecord& d, int64_t now_ms, std::string_view site,
                             const DeviceOtaStatus* ota = nullptr);
// Events between two snapshots of one device: "device_approved" / "device_rejected" when the state
// changes, "config_ack" when the acked or last-result revision changes. JSON texts for <prefix>/events.
std::vector<std::string> DeviceEvents(const DeviceRecord& before, const DeviceRecord& after, int64_t now_ms,
                                      std::string_view site);

}  // namespace uwb
