#include "daemon/ingest/gateway_ota_control.h"

#include <spdlog/spdlog.h>

#include "daemon/core/gateway_core.h"

namespace uwb {
namespace {

void SendOtaCommand(GatewayCore& core, uint64_t device_id, BoardCommand command, uint32_t duration_ms,
                    const char* what) {
  core.SendCommand(device_id, command, duration_ms, [device_id, what](Result<ControlReply> r) {
    if (!r.ok()) spdlog::info("device {:#018x}: {} not sent: {}", device_id, what, r.status().ToString());
  });
}

}  // namespace

void GatewayOtaControl::Offer(uint64_t device_id, uint32_t image_id) {
  post_([device_id, image_id](GatewayCore& core) {
    const Status st = core.OfferImage(device_id, image_id);
    if (!st.ok()) {
      spdlog::info("device {:#018x}: offer of image {} not sent (offered again when it is back): {}", device_id,
                   image_id, st.ToString());
    }
  });
}

void GatewayOtaControl::Apply(uint64_t device_id, uint32_t delay_ms) {
  post_([device_id, delay_ms](GatewayCore& core) {
    SendOtaCommand(core, device_id, BoardCommand::kOtaApply, delay_ms, "OTA_APPLY");
  });
}

void GatewayOtaControl::Abort(uint64_t device_id) {
  post_([device_id](GatewayCore& core) { SendOtaCommand(core, device_id, BoardCommand::kOtaAbort, 0, "OTA_ABORT"); });
}

}  // namespace uwb
