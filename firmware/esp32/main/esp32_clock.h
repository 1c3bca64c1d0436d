// Esp32Clock: hal::Clock over esp_timer (the 64-bit microsecond system timer).
//
// NowNs() is esp_timer_get_time() in nanoseconds (1 us resolution). SetTimer() arms a one-shot
// esp_timer for the deadline rounded up to the next microsecond; its callback (esp_timer task) only
// notifies the firmware task (kEventTimer), whose loop calls DispatchIfDue(): the sink runs there,
// never from inside SetTimer() and never concurrently with the firmware. A stale expiry (the timer
// was replaced or cancelled meanwhile) is ignored because DispatchIfDue() checks the deadline.
// Threading: all methods but the esp_timer callback from the firmware task.
#pragma once

#include <cstdint>

#include "esp_err.h"
#include "esp_timer.h"
#include "firmware/hal/clock.h"
#include "freertos/FreeRTOS.h"
#include "freertos/task.h"

namespace uwb::esp32 {

class Esp32Clock final : public hal::Clock {
 public:
  // Creates the esp_timer; `task` receives kEventTimer.
  esp_err_t Init(TaskHandle_t task);

  int64_t NowNs() const override;
  void SetTimerSink(hal::TimerSink* sink) override { sink_ = sink; }
  void SetTimer(int64_t deadline_ns) override;
  void CancelTimer() override;

  // From the firmware task after a kEventTimer: delivers the expiry if the deadline has passed
  // (re-arms for the remainder if woken early).
  void DispatchIfDue();

 private:
  static void OnExpiry(void* arg);
  void Arm(int64_t now_ns);

  esp_timer_handle_t timer_ = nullptr;
  TaskHandle_t task_ = nullptr;
  hal::TimerSink* sink_ = nullptr;
  bool armed_ = false;
  int64_t deadline_ns_ = 0;
};

}  // namespace uwb::esp32
