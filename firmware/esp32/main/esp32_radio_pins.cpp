#include "esp32_radio_pins.h"

#include "driver/gpio.h"
#include "esp_rom_sys.h"
#include "firmware_events.h"

namespace uwb::esp32 {
namespace {
gpio_num_t Pin(int n) { return static_cast<gpio_num_t>(n); }
}  // namespace

esp_err_t Esp32RadioPins::Init(const RadioPinConfig& config, TaskHandle_t task) {
  config_ = config;
  task_ = task;
  gpio_config_t rst = {};
  rst.pin_bit_mask = 1ULL << config.reset;
  rst.mode = GPIO_MODE_OUTPUT_OD;
  esp_err_t err = gpio_config(&rst);
  if (err != ESP_OK) return err;
  gpio_set_level(Pin(config.reset), 1);  // released

  if (config.wakeup >= 0) {
    gpio_config_t wk = {};
    wk.pin_bit_mask = 1ULL << config.wakeup;
    wk.mode = GPIO_MODE_OUTPUT;
    err = gpio_config(&wk);
    if (err != ESP_OK) return err;
    gpio_set_level(Pin(config.wakeup), 0);
  }

  gpio_config_t irq = {};
  irq.pin_bit_mask = 1ULL << config.irq;
  irq.mode = GPIO_MODE_INPUT;  // GPIO 34..39 have no pull resistors; the DW3000 drives IRQ
  irq.intr_type = GPIO_INTR_HIGH_LEVEL;
  err = gpio_config(&irq);
  if (err != ESP_OK) return err;
  gpio_intr_disable(Pin(config.irq));
  err = gpio_install_isr_service(0);
  if (err != ESP_OK && err != ESP_ERR_INVALID_STATE) return err;  // INVALID_STATE: already installed
  return gpio_isr_handler_add(Pin(config.irq), &Esp32RadioPins::Isr, this);
}

void Esp32RadioPins::SetReset(bool asserted) {
  gpio_set_level(Pin(config_.reset), asserted ? 0 : 1);
  if (asserted) esp_rom_delay_us(10);  // RSTn low pulse (the DW3000 needs > 10 ns)
}

bool Esp32RadioPins::IrqLevel() const { return gpio_get_level(Pin(config_.irq)) != 0; }

bool Esp32RadioPins::SetWakeup(bool high) {
  if (config_.wakeup < 0) return false;
  gpio_set_level(Pin(config_.wakeup), high ? 1 : 0);
  return true;
}

void Esp32RadioPins::RearmIrq() { gpio_intr_enable(Pin(config_.irq)); }
void Esp32RadioPins::MaskIrq() { gpio_intr_disable(Pin(config_.irq)); }

void Esp32RadioPins::Isr(void* arg) {
  auto* self = static_cast<Esp32RadioPins*>(arg);
  gpio_intr_disable(Pin(self->config_.irq));  // level interrupt: masked until the task re-arms it
  BaseType_t woken = pdFALSE;
  xTaskNotifyFromISR(self->task_, kEventRadioIrq, eSetBits, &woken);
  portYIELD_FROM_ISR(woken);
}

}  // namespace uwb::esp32
