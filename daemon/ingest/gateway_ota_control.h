// GatewayOtaControl: the daemon's BoardOtaControl (daemon/ota/board_ota_control.h) for the rollout
// engine. The engine calls it on the store thread; each call is posted to the gateway thread, where
// Offer becomes GatewayCore::OfferImage and Apply / Abort a Command downlink (COMMAND_TYPE_OTA_APPLY
// with duration_ms = the delay, COMMAND_TYPE_OTA_ABORT) through GatewayCore::SendCommand, the path
// of the operator's identify / reboot. Fire and forget: a board without a session drops it (logged);
// the engine offers again when the board comes back (Hello) or reports IDLE.
// Thread-safety: any thread (it only posts). `post` must run its argument on the core's thread.
#pragma once

#include <functional>

#include "daemon/ota/board_ota_control.h"

namespace uwb {

class GatewayCore;

class GatewayOtaControl final : public BoardOtaControl {
 public:
  using PostToCore = std::function<void(std::function<void(GatewayCore&)>)>;
  explicit GatewayOtaControl(PostToCore post) : post_(std::move(post)) {}

  void Offer(uint64_t device_id, uint32_t image_id) override;
  void Apply(uint64_t device_id, uint32_t delay_ms) override;
  void Abort(uint64_t device_id) override;

 private:
  PostToCore post_;
};

}  // namespace uwb
