#include "firmware/sim/sim_flash.h"

#include <algorithm>
#include <cstring>

namespace uwb::sim {

SimFlash::SimFlash(int slots, size_t slot_size, int running_slot)
    : slot_size_(slot_size),
      slots_(static_cast<size_t>(std::max(slots, 2)), std::vector<uint8_t>(slot_size, 0xFF)),
      running_(running_slot),
      boot_(running_slot) {}

void SimFlash::Format(size_t slot_size) {
  slot_size_ = slot_size;
  for (auto& s : slots_) s.assign(slot_size, 0xFF);
  running_ = boot_ = 0;
}

Status SimFlash::Check(int slot, size_t offset, size_t len) const {
  if (slot < 0 || slot >= SlotCount()) return Status(StatusCode::kInvalidArgument, "no such slot");
  if (offset > slot_size_ || len > slot_size_ - offset) {
    return Status(StatusCode::kOutOfRange, "outside the slot");
  }
  return Status::Ok();
}

Status SimFlash::Erase(int slot) {
  if (Status s = Check(slot, 0, 0); !s.ok()) return s;
  if (slot == running_) return Status(StatusCode::kFailedPrecondition, "slot is running");
  std::fill(slots_[static_cast<size_t>(slot)].begin(), slots_[static_cast<size_t>(slot)].end(), 0xFF);
  return Status::Ok();
}

Status SimFlash::Write(int slot, size_t offset, const uint8_t* data, size_t len) {
  if (Status s = Check(slot, offset, len); !s.ok()) return s;
  if (slot == running_) return Status(StatusCode::kFailedPrecondition, "slot is running");
  auto& bytes = slots_[static_cast<size_t>(slot)];
  for (size_t i = 0; i < len; ++i) bytes[offset + i] &= data[i];
  return Status::Ok();
}

Status SimFlash::Read(int slot, size_t offset, uint8_t* out, size_t len) const {
  if (Status s = Check(slot, offset, len); !s.ok()) return s;
  if (len != 0) std::memcpy(out, slots_[static_cast<size_t>(slot)].data() + offset, len);
  return Status::Ok();
}

Status SimFlash::MarkBoot(int slot) {
  if (Status s = Check(slot, 0, 0); !s.ok()) return s;
  boot_ = slot;
  return Status::Ok();
}

}  // namespace uwb::sim
