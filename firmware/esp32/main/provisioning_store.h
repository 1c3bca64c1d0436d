// ProvisioningStore: the board's ProvisioningRecord (firmware/app/provisioning.h) as one NVS blob
// ("prov" in namespace "uwbprov"). NVS checks the blob's CRC; DecodeProvisioningRecord checks its
// layout. Threading: called from the console task and once at boot (before the firmware task).
#pragma once

#include "esp_err.h"
#include "firmware/app/provisioning.h"

namespace uwb::esp32 {

// Loads the record. ESP_ERR_NVS_NOT_FOUND when the board was never provisioned, ESP_ERR_INVALID_CRC
// for a record that does not decode; `out` is untouched then.
esp_err_t LoadProvisioning(ProvisioningRecord* out);
esp_err_t SaveProvisioning(const ProvisioningRecord& record);

}  // namespace uwb::esp32
