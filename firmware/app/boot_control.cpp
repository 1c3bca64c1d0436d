#include "firmware/app/boot_control.h"

#include <array>

#include "uwb/v1/device.npb.h"

namespace uwb {
namespace {

constexpr uint8_t kBootRecordFormat = 1;

void Put16(uint8_t* p, uint16_t v) {
  p[0] = uint8_t(v);
  p[1] = uint8_t(v >> 8);
}
void Put32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}
uint16_t Get16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
uint32_t Get32(const uint8_t* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
void PutVersion(uint8_t* p, const ota::FirmwareVersion& v) {
  Put16(p, v.major);
  Put16(p + 2, v.minor);
  Put16(p + 4, v.patch);
}
ota::FirmwareVersion GetVersion(const uint8_t* p) { return {Get16(p), Get16(p + 2), Get16(p + 4)}; }

}  // namespace

BootRecord BootControl::Load(int booted_slot) const {
  BootRecord r;
  r.confirmed_slot = uint8_t(booted_slot < 0 ? 0 : booted_slot);
  std::array<uint8_t, kBootRecordBytes> b{};
  const Result<size_t> n = store_.Load(b);
  if (!n.ok() || n.value() != kBootRecordBytes || b[0] != kBootRecordFormat) return r;
  r.confirmed_slot = b[1];
  r.trial_slot = b[2];
  r.trial_boots = b[3];
  r.min_security_version = Get32(&b[4]);
  r.trial_image_id = Get32(&b[8]);
  r.trial_security_version = Get32(&b[12]);
  r.trial_version = GetVersion(&b[16]);
  r.last_state = b[22];
  r.last_error = b[23];
  r.last_image_id = Get32(&b[24]);
  r.last_version = GetVersion(&b[28]);
  // Values the firmware never writes are read as "none" (they are later cast to the proto enums).
  if (r.last_state != uwb_v1_OtaState_OTA_STATE_APPLIED && r.last_state != uwb_v1_OtaState_OTA_STATE_ROLLED_BACK) {
    r.last_state = 0;
  }
  if (r.last_error > uwb_v1_OtaError_OTA_ERROR_RESET_IN_TRIAL) r.last_error = uwb_v1_OtaError_OTA_ERROR_NONE;
  return r;
}

Status BootControl::Save(const BootRecord& r) {
  std::array<uint8_t, kBootRecordBytes> b{};
  b[0] = kBootRecordFormat;
  b[1] = r.confirmed_slot;
  b[2] = r.trial_slot;
  b[3] = r.trial_boots;
  Put32(&b[4], r.min_security_version);
  Put32(&b[8], r.trial_image_id);
  Put32(&b[12], r.trial_security_version);
  PutVersion(&b[16], r.trial_version);
  b[22] = r.last_state;
  b[23] = r.last_error;
  Put32(&b[24], r.last_image_id);
  PutVersion(&b[28], r.last_version);
  return store_.Save(b);
}

Result<ota::ImageHeader> VerifySlotImage(const hal::Flash& flash, int slot) {
  ota::HeaderBytes hb{};
  if (const Status s = flash.Read(slot, 0, hb.data(), hb.size()); !s.ok()) return s;
  Result<ota::ImageHeader> h = ota::DecodeImageHeader(hb);
  if (!h.ok()) return Status(StatusCode::kDataLoss, "image slot: no valid header");
  if (size_t{h.value().payload_size} > flash.SlotSize() - ota::kImageHeaderBytes) {
    return Status(StatusCode::kDataLoss, "image slot: payload larger than the slot");
  }
  ota::ImagePayloadHasher hasher;
  std::array<uint8_t, 256> buf{};
  size_t done = 0;
  while (done < h.value().payload_size) {
    const size_t n = h.value().payload_size - done < buf.size() ? h.value().payload_size - done : buf.size();
    if (const Status s = flash.Read(slot, ota::kImageHeaderBytes + done, buf.data(), n); !s.ok()) return s;
    hasher.Update(std::span<const uint8_t>(buf.data(), n));
    done += n;
  }
  if (hasher.Finish() != h.value().payload_sha256) {
    return Status(StatusCode::kDataLoss, "image slot: payload SHA-256 mismatch");
  }
  return h;
}

ota::FirmwareVersion SlotVersion(const hal::Flash& flash, int slot, const ota::FirmwareVersion& factory) {
  ota::HeaderBytes hb{};
  if (!flash.Read(slot, 0, hb.data(), hb.size()).ok()) return factory;
  const Result<ota::ImageHeader> h = ota::DecodeImageHeader(hb);
  return h.ok() ? h.value().version : factory;
}

int BootLoaderSelect(hal::Storage* storage, size_t boot_control_offset, hal::Flash* flash) {
  BootControl control(storage, boot_control_offset);
  BootRecord r = control.Load(flash->BootSlot());
  const int slots = flash->SlotCount();
  if (r.confirmed_slot >= slots) r.confirmed_slot = 0;  // a damaged record: the factory slot
  if (r.trial_slot != kNoSlot) {
    const bool intact = r.trial_slot < slots && r.trial_slot != r.confirmed_slot &&
                        VerifySlotImage(*flash, r.trial_slot).ok();
    if (r.trial_boots == 0 && intact) {
      r.trial_boots = 1;
      if (control.Save(r).ok()) {
        // Ignored: the slot was range-checked above; MarkBoot fails only for a bad slot.
        flash->MarkBoot(r.trial_slot).IgnoreError();
        return r.trial_slot;
      }
    } else {
      r.last_state = uint8_t(uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
      r.last_error = uint8_t(intact ? uwb_v1_OtaError_OTA_ERROR_RESET_IN_TRIAL : uwb_v1_OtaError_OTA_ERROR_FLASH);
      r.last_image_id = r.trial_image_id;
      r.last_version = r.trial_version;
      r.trial_slot = kNoSlot;
      r.trial_boots = 0;
      // Ignored: unsaved, the next reset decides the same again (a trial that was booted once is
      // never booted again: its record still says trial boots 1).
      control.Save(r).IgnoreError();
    }
  }
  // Ignored: confirmed_slot is in range (checked above).
  flash->MarkBoot(r.confirmed_slot).IgnoreError();
  return r.confirmed_slot;
}

}  // namespace uwb
