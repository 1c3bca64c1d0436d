// The rollback seam of an OTA update (CONFIG_BOOTLOADER_APP_ROLLBACK_ENABLE).
//
// After an update the bootloader starts the new image in state PENDING_VERIFY; unless it is
// confirmed before the next reset, the bootloader rolls back to the previous slot. The health check
// that should decide is issue 14's (OTA), which is not built yet. Until then the firmware task calls
// OtaHealthCheckHook() with an INTERIM verdict: the radio came up and Board::Boot() succeeded
// (app_main.cpp). Issue 14 replaces that verdict (e.g. "the gateway session was established"), not
// this function.
#pragma once

namespace uwb::esp32 {

// Does nothing unless the running image is PENDING_VERIFY. Then: healthy ->
// esp_ota_mark_app_valid_cancel_rollback(); not healthy -> esp_ota_mark_app_invalid_rollback_and_reboot()
// (returns only if no other image is bootable). Logs what it did.
void OtaHealthCheckHook(bool healthy, const char* reason);

}  // namespace uwb::esp32
