#include "daemon/ota/rollout_feed.h"

namespace uwb {

bool FeedRolloutEngine(RolloutEngine& engine, uint64_t device_id, const v1::UplinkMessage& uplink) {
  switch (uplink.item_case()) {
    case v1::UplinkMessage::kHello:
      engine.OnBoardOnline(device_id, uplink.hello().firmware_version());
      return true;
    case v1::UplinkMessage::kOtaStatus:
      engine.OnOtaStatus(device_id, uplink.ota_status());
      return true;
    default:
      return false;
  }
}

}  // namespace uwb
