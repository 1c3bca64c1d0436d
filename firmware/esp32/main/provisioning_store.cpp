#include "provisioning_store.h"

#include <array>

#include "nvs.h"

namespace uwb::esp32 {
namespace {
constexpr const char* kNamespace = "uwbprov";
constexpr const char* kKey = "prov";
}  // namespace

esp_err_t LoadProvisioning(ProvisioningRecord* out) {
  nvs_handle_t h = 0;
  esp_err_t err = nvs_open(kNamespace, NVS_READONLY, &h);
  if (err != ESP_OK) return err;  // NOT_FOUND when the namespace was never written
  std::array<uint8_t, kProvisioningRecordBytes> buf{};
  size_t len = buf.size();
  err = nvs_get_blob(h, kKey, buf.data(), &len);
  nvs_close(h);
  if (err != ESP_OK) return err;
  ProvisioningRecord rec;
  if (!DecodeProvisioningRecord(std::span<const uint8_t>(buf.data(), len), &rec).ok()) return ESP_ERR_INVALID_CRC;
  *out = rec;
  return ESP_OK;
}

esp_err_t SaveProvisioning(const ProvisioningRecord& record) {
  std::array<uint8_t, kProvisioningRecordBytes> buf{};
  const Result<size_t> n = EncodeProvisioningRecord(record, buf);
  if (!n.ok()) return ESP_ERR_INVALID_SIZE;
  nvs_handle_t h = 0;
  esp_err_t err = nvs_open(kNamespace, NVS_READWRITE, &h);
  if (err != ESP_OK) return err;
  err = nvs_set_blob(h, kKey, buf.data(), n.value());
  if (err == ESP_OK) err = nvs_commit(h);
  nvs_close(h);
  return err;
}

}  // namespace uwb::esp32
