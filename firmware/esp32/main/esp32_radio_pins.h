// Esp32RadioPins: the DW3000's RadioPins on ESP32 GPIOs, and the IRQ interrupt that wakes the
// firmware task.
//
// RSTn is driven open-drain (low = reset, released = high-Z, the module pulls it up). The IRQ line
// (active high) raises a level interrupt; the ISR masks it and notifies the firmware task
// (kEventRadioIrq), which calls Dw3000Radio::OnIrq() and then RearmIrq(). A level interrupt cannot
// miss an event that is still pending when the task re-arms it. WAKEUP is optional (-1: not wired).
// Threading: SetReset/IrqLevel/SetWakeup/RearmIrq from the firmware task; the ISR touches only the
// interrupt mask and the task notification.
#pragma once

#include "esp_err.h"
#include "firmware/drivers/dw3000/spi_bus.h"
#include "freertos/FreeRTOS.h"
#include "freertos/task.h"

namespace uwb::esp32 {

struct RadioPinConfig {
  int reset = 27;
  int irq = 34;
  int wakeup = -1;
};

class Esp32RadioPins final : public drivers::dw3000::RadioPins {
 public:
  // Configures the pins and installs the IRQ handler; `task` receives kEventRadioIrq. The
  // interrupt starts masked: call RearmIrq() once the radio is up.
  esp_err_t Init(const RadioPinConfig& config, TaskHandle_t task);

  void SetReset(bool asserted) override;
  bool IrqLevel() const override;
  bool SetWakeup(bool high) override;

  void RearmIrq();
  void MaskIrq();

 private:
  static void Isr(void* arg);

  RadioPinConfig config_;
  TaskHandle_t task_ = nullptr;
};

}  // namespace uwb::esp32
