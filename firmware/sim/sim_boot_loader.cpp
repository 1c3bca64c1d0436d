#include "firmware/sim/sim_boot_loader.h"

#include <array>
#include <cstring>

#include "core/ota/firmware_image.h"
#include "firmware/app/boot_control.h"

namespace uwb::sim {

int SimBootLoader::Reset() {
  ++resets_;
  const int slot = BootLoaderSelect(storage_, offset_, flash_);
  flash_->Reboot();
  bool no_radio = false;
  ota::HeaderBytes hb{};
  if (flash_->Read(slot, 0, hb.data(), hb.size()).ok() && ota::DecodeImageHeader(hb).ok()) {
    constexpr size_t n = sizeof(kSimNoRadioMarker) - 1;
    std::array<uint8_t, n> head{};
    no_radio = ota::DecodeImageHeader(hb).value().payload_size >= n &&
               flash_->Read(slot, ota::kImageHeaderBytes, head.data(), n).ok() &&
               std::memcmp(head.data(), kSimNoRadioMarker, n) == 0;
  }
  if (radio_ != nullptr) radio_->SetDown(no_radio);
  return slot;
}

}  // namespace uwb::sim
