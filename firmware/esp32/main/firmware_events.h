// The firmware task's wake-up reasons: FreeRTOS task-notification bits set by the IRQ ISR, the
// esp_timer callback and the BLE host task, consumed by the task loop (app_main.cpp).
#pragma once

#include <cstdint>

namespace uwb::esp32 {

inline constexpr uint32_t kEventRadioIrq = 1u << 0;  // DW3000 IRQ line went high
inline constexpr uint32_t kEventTimer = 1u << 1;     // the hal::Clock deadline may have passed
inline constexpr uint32_t kEventBle = 1u << 2;       // a GATT access or connection change waits

}  // namespace uwb::esp32
