// DeviceOtaStatus -> uwb.v1.api.DeviceOta (see device_ota_convert.h).
#include "daemon/api/device_ota_convert.h"

namespace uwb {

namespace api = ::uwb::v1::api;

api::DeviceOtaState DeviceOtaStateToProto(v1::OtaState s) {
  switch (s) {
    case v1::OTA_STATE_IDLE: return api::DEVICE_OTA_STATE_IDLE;
    case v1::OTA_STATE_DOWNLOADING: return api::DEVICE_OTA_STATE_DOWNLOADING;
    case v1::OTA_STATE_VERIFYING: return api::DEVICE_OTA_STATE_VERIFYING;
    case v1::OTA_STATE_READY: return api::DEVICE_OTA_STATE_READY;
    case v1::OTA_STATE_APPLIED: return api::DEVICE_OTA_STATE_APPLIED;
    case v1::OTA_STATE_FAILED: return api::DEVICE_OTA_STATE_FAILED;
    case v1::OTA_STATE_TRIAL: return api::DEVICE_OTA_STATE_TRIAL;
    case v1::OTA_STATE_ROLLED_BACK: return api::DEVICE_OTA_STATE_ROLLED_BACK;
    default: return api::DEVICE_OTA_STATE_UNSPECIFIED;
  }
}

void DeviceOtaToProto(const DeviceOtaStatus& s, api::DeviceOta* out) {
  out->set_state(DeviceOtaStateToProto(s.state));
  out->set_image_id(s.image_id);
  out->set_image_version(s.image_version);
  out->set_bytes_received(s.bytes_received);
  out->set_image_size_bytes(s.image_size_bytes);
  out->set_error(OtaErrorShortName(s.error));
  out->set_error_detail(s.error_detail);
  out->set_running_version(s.running_version);
  out->set_updated_ms(s.updated_ms);
}

}  // namespace uwb
