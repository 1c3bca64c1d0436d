#include "ota_health.h"

#include "esp_log.h"
#include "esp_ota_ops.h"

namespace uwb::esp32 {
namespace {
constexpr const char* kTag = "uwb_ota";
}  // namespace

void OtaHealthCheckHook(bool healthy, const char* reason) {
  esp_ota_img_states_t state = ESP_OTA_IMG_UNDEFINED;
  if (esp_ota_get_state_partition(esp_ota_get_running_partition(), &state) != ESP_OK ||
      state != ESP_OTA_IMG_PENDING_VERIFY) {
    return;  // factory-flashed or already confirmed: nothing to decide
  }
  if (healthy) {
    const esp_err_t err = esp_ota_mark_app_valid_cancel_rollback();
    ESP_LOGI(kTag, "new image confirmed (%s): %s", reason, esp_err_to_name(err));
    return;
  }
  ESP_LOGE(kTag, "new image failed its health check (%s): rolling back", reason);
  const esp_err_t err = esp_ota_mark_app_invalid_rollback_and_reboot();
  ESP_LOGE(kTag, "rollback impossible: %s", esp_err_to_name(err));
}

}  // namespace uwb::esp32
