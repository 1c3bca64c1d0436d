#include "board_io.h"

#include "driver/gpio.h"
#include "esp_timer.h"
#include "freertos/FreeRTOS.h"
#include "freertos/task.h"

namespace uwb::esp32 {
namespace {
gpio_num_t Pin(int n) { return static_cast<gpio_num_t>(n); }
}  // namespace

void BoardIo::Init(int led0, int led1, int button0) {
  // LED 1 counts only with LED 0 (indices are dense).
  leds_[0] = led0;
  leds_[1] = led0 >= 0 ? led1 : -1;
  led_count_ = led0 < 0 ? 0 : (led1 < 0 ? 1 : 2);
  for (int i = 0; i < led_count_; ++i) {
    gpio_config_t c = {};
    c.pin_bit_mask = 1ULL << leds_[i];
    c.mode = GPIO_MODE_OUTPUT;
    if (gpio_config(&c) == ESP_OK) gpio_set_level(Pin(leds_[i]), 0);
  }
  button_ = button0;
  if (button_ >= 0) {
    gpio_config_t c = {};
    c.pin_bit_mask = 1ULL << button_;
    c.mode = GPIO_MODE_INPUT;
    c.pull_up_en = GPIO_PULLUP_ENABLE;
    if (gpio_config(&c) != ESP_OK) button_ = -1;
  }
}

void BoardIo::SetLed(int index, bool on) {
  if (index < 0 || index >= led_count_) return;
  gpio_set_level(Pin(leds_[index]), on ? 1 : 0);
}

bool BoardIo::ButtonPressed(int index) const {
  if (index != 0 || button_ < 0) return false;
  const bool raw = gpio_get_level(Pin(button_)) == 0;  // active low
  const int64_t now = esp_timer_get_time();
  if (raw != last_raw_) {
    last_raw_ = raw;
    last_change_us_ = now;
  } else if (now - last_change_us_ >= kDebounceUs) {
    stable_ = raw;
  }
  return stable_;
}

void BoardIo::BlinkCode(int count) {
  SetLed(1, true);
  for (int i = 0; i < count; ++i) {
    SetLed(0, true);
    vTaskDelay(pdMS_TO_TICKS(200));
    SetLed(0, false);
    vTaskDelay(pdMS_TO_TICKS(300));
  }
  vTaskDelay(pdMS_TO_TICKS(1500));
}

}  // namespace uwb::esp32
