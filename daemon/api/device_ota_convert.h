// A board's latest OTA status (daemon/ota/device_ota_table.h) as uwb.v1.api.DeviceOta
// (devices.proto). Thread-safety: reentrant.
#pragma once

#include "daemon/ota/device_ota_table.h"
#include "uwb/v1/devices.pb.h"

namespace uwb {

v1::api::DeviceOtaState DeviceOtaStateToProto(v1::OtaState s);
void DeviceOtaToProto(const DeviceOtaStatus& s, v1::api::DeviceOta* out);

}  // namespace uwb
