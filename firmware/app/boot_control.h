// Boot control for A/B firmware updates (issue 14; docs/protocol.md, "Firmware updates"): which
// image slot is confirmed, which one is on trial, and the board's minimum security version, kept as
// a power-safe RecordStore record, plus the boot loader's decision at every reset.
//
// Record payload (BootRecord, 36 bytes, little-endian):
//   0 u8 format (1)  1 u8 confirmed slot  2 u8 trial slot (0xFF none)  3 u8 trial boots
//   4 u32 min security version   8 u32 trial image id   12 u32 trial security version
//   16 u16 x3 trial version (major, minor, patch)
//   22 u8 last state (uwb_v1_OtaState: 0 none, APPLIED, ROLLED_BACK)  23 u8 last error (OtaError)
//   24 u32 last image id   28 u16 x3 last image version   34 u16 reserved
// No record (factory-new): the slot the platform booted is confirmed, no trial, minimum 0.
//
// The trial protocol: OTA_APPLY writes {trial slot, trial boots 0} (BootControl::Save) and resets.
// BootLoaderSelect() (run by the boot loader before the application, at every reset) then:
//   - trial slot set, trial boots 0, and the slot holds an intact image (VerifySlotImage): counts the
//     boot (trial boots 1) and boots it;
//   - trial slot set otherwise (a reset before the application confirmed it, or a damaged image):
//     clears the trial, records ROLLED_BACK with RESET_IN_TRIAL (or FLASH for a damaged image) and
//     boots the confirmed slot.
// The application confirms (confirmed := trial slot, minimum := max(minimum, trial security
// version), last state APPLIED) or fails the trial (trial cleared, ROLLED_BACK HEALTH_CHECK) and
// resets. Every step is one record Save, so a power cut at any byte leaves either the old or the new
// record, and both boot an intact image.
//
// Memory: no heap. Threading: one execution context. Ownership: storage and flash are borrowed.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"
#include "core/ota/firmware_image.h"
#include "firmware/app/record_store.h"
#include "firmware/hal/flash.h"
#include "firmware/hal/storage.h"

namespace uwb {

inline constexpr uint8_t kNoSlot = 0xFF;
inline constexpr size_t kBootRecordBytes = 36;
inline constexpr size_t kBootControlSlotBytes = 64;  // RecordStore slot (2 of them)

struct BootRecord {
  uint8_t confirmed_slot = 0;
  uint8_t trial_slot = kNoSlot;
  uint8_t trial_boots = 0;
  uint32_t min_security_version = 0;
  uint32_t trial_image_id = 0;
  uint32_t trial_security_version = 0;
  ota::FirmwareVersion trial_version;
  uint8_t last_state = 0;  // uwb_v1_OtaState of the last update's outcome, 0 for none
  uint8_t last_error = 0;  // uwb_v1_OtaError
  uint32_t last_image_id = 0;
  ota::FirmwareVersion last_version;
};

class BootControl {
 public:
  // REQUIRES: offset + 2 * kBootControlSlotBytes <= storage->Size().
  BootControl(hal::Storage* storage, size_t offset) : store_(storage, offset, kBootControlSlotBytes) {}

  // The stored record; without one (or a malformed one) the factory default with `booted_slot`
  // confirmed.
  BootRecord Load(int booted_slot) const;
  // The storage's error on failure (the previous record survives).
  Status Save(const BootRecord& record);

 private:
  RecordStore store_;
};

// Checks the image in `slot`: the header decodes (DecodeImageHeader) and the payload's SHA-256
// (read back from flash) matches it. kDataLoss naming what is wrong; the flash's error on a read
// failure. Does not check the signature (the download did, before the image could be applied).
Result<ota::ImageHeader> VerifySlotImage(const hal::Flash& flash, int slot);

// The version of the image in `slot`: its header's, or `factory` when the slot has no valid header
// (the factory image in slot 0 carries none).
ota::FirmwareVersion SlotVersion(const hal::Flash& flash, int slot, const ota::FirmwareVersion& factory);

// The boot loader's step at a reset (see the top of the file): decides the slot, updates the
// record, MarkBoot()s the slot and returns it. A record that cannot be saved still boots the
// confirmed slot.
int BootLoaderSelect(hal::Storage* storage, size_t boot_control_offset, hal::Flash* flash);

}  // namespace uwb
