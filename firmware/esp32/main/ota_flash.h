// OtaFlash: hal::Flash over the two OTA app partitions (partitions.csv: ota_0, ota_1) with
// esp_partition (erase/write/read) and esp_ota_ops (running and boot slot, MarkBoot).
//
// MarkBoot() is esp_ota_set_boot_partition(), which verifies the image (header, SHA-256) first: a
// bad image is refused with kDataLoss and the boot slot stays. With
// CONFIG_BOOTLOADER_APP_ROLLBACK_ENABLE (sdkconfig.defaults) a newly booted image stays
// PENDING_VERIFY until ota_health.h confirms it.
// Threading: one context (the firmware task). Erase() blocks for the erase (seconds for a slot).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "esp_partition.h"
#include "firmware/hal/flash.h"

namespace uwb::esp32 {

class OtaFlash final : public hal::Flash {
 public:
  // Finds ota_0 and ota_1; false if the partition table lacks them.
  bool Init();

  int SlotCount() const override { return 2; }
  size_t SlotSize() const override;
  int RunningSlot() const override;
  int BootSlot() const override;
  Status Erase(int slot) override;
  Status Write(int slot, size_t offset, const uint8_t* data, size_t len) override;
  Status Read(int slot, size_t offset, uint8_t* out, size_t len) const override;
  Status MarkBoot(int slot) override;

 private:
  int SlotOf(const esp_partition_t* p) const;
  Status CheckRange(int slot, size_t offset, size_t len) const;

  std::array<const esp_partition_t*, 2> slots_{};
};

}  // namespace uwb::esp32
