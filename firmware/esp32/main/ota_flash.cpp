#include "ota_flash.h"

#include "esp_ota_ops.h"

namespace uwb::esp32 {

bool OtaFlash::Init() {
  slots_[0] = esp_partition_find_first(ESP_PARTITION_TYPE_APP, ESP_PARTITION_SUBTYPE_APP_OTA_0, nullptr);
  slots_[1] = esp_partition_find_first(ESP_PARTITION_TYPE_APP, ESP_PARTITION_SUBTYPE_APP_OTA_1, nullptr);
  return slots_[0] != nullptr && slots_[1] != nullptr;
}

size_t OtaFlash::SlotSize() const {
  if (slots_[0] == nullptr || slots_[1] == nullptr) return 0;
  return slots_[0]->size < slots_[1]->size ? slots_[0]->size : slots_[1]->size;
}

int OtaFlash::SlotOf(const esp_partition_t* p) const {
  for (int i = 0; i < 2; ++i) {
    if (p != nullptr && slots_[static_cast<size_t>(i)] != nullptr &&
        p->address == slots_[static_cast<size_t>(i)]->address) {
      return i;
    }
  }
  return -1;
}

int OtaFlash::RunningSlot() const { return SlotOf(esp_ota_get_running_partition()); }
int OtaFlash::BootSlot() const { return SlotOf(esp_ota_get_boot_partition()); }

Status OtaFlash::CheckRange(int slot, size_t offset, size_t len) const {
  if (slot < 0 || slot > 1 || slots_[static_cast<size_t>(slot)] == nullptr) {
    return Status(StatusCode::kInvalidArgument, "ota flash: no such slot");
  }
  if (offset > SlotSize() || len > SlotSize() - offset) return Status(StatusCode::kOutOfRange, "ota flash: outside the slot");
  return Status::Ok();
}

Status OtaFlash::Erase(int slot) {
  if (const Status s = CheckRange(slot, 0, 0); !s.ok()) return s;
  if (slot == RunningSlot()) return Status(StatusCode::kFailedPrecondition, "ota flash: cannot erase the running slot");
  const esp_partition_t* p = slots_[static_cast<size_t>(slot)];
  if (esp_partition_erase_range(p, 0, p->size) != ESP_OK) return Status(StatusCode::kUnavailable, "ota flash: erase failed");
  return Status::Ok();
}

Status OtaFlash::Write(int slot, size_t offset, const uint8_t* data, size_t len) {
  if (const Status s = CheckRange(slot, offset, len); !s.ok()) return s;
  if (slot == RunningSlot()) return Status(StatusCode::kFailedPrecondition, "ota flash: cannot write the running slot");
  if (esp_partition_write(slots_[static_cast<size_t>(slot)], offset, data, len) != ESP_OK) {
    return Status(StatusCode::kUnavailable, "ota flash: write failed");
  }
  return Status::Ok();
}

Status OtaFlash::Read(int slot, size_t offset, uint8_t* out, size_t len) const {
  if (const Status s = CheckRange(slot, offset, len); !s.ok()) return s;
  if (esp_partition_read(slots_[static_cast<size_t>(slot)], offset, out, len) != ESP_OK) {
    return Status(StatusCode::kUnavailable, "ota flash: read failed");
  }
  return Status::Ok();
}

Status OtaFlash::MarkBoot(int slot) {
  if (const Status s = CheckRange(slot, 0, 0); !s.ok()) return s;
  const esp_err_t err = esp_ota_set_boot_partition(slots_[static_cast<size_t>(slot)]);
  if (err == ESP_ERR_OTA_VALIDATE_FAILED) return Status(StatusCode::kDataLoss, "ota flash: the slot holds no valid image");
  if (err != ESP_OK) return Status(StatusCode::kUnavailable, "ota flash: esp_ota_set_boot_partition failed");
  return Status::Ok();
}

}  // namespace uwb::esp32
