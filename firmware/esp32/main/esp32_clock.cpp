#include "esp32_clock.h"

#include "firmware_events.h"

namespace uwb::esp32 {

esp_err_t Esp32Clock::Init(TaskHandle_t task) {
  task_ = task;
  esp_timer_create_args_t args = {};
  args.callback = &Esp32Clock::OnExpiry;
  args.arg = this;
  args.dispatch_method = ESP_TIMER_TASK;
  args.name = "uwb_clock";
  return esp_timer_create(&args, &timer_);
}

int64_t Esp32Clock::NowNs() const { return esp_timer_get_time() * 1000; }

void Esp32Clock::Arm(int64_t now_ns) {
  esp_timer_stop(timer_);  // ESP_ERR_INVALID_STATE when not running: nothing to stop
  const int64_t wait_ns = deadline_ns_ > now_ns ? deadline_ns_ - now_ns : 0;
  const uint64_t wait_us = static_cast<uint64_t>((wait_ns + 999) / 1000);
  if (esp_timer_start_once(timer_, wait_us) != ESP_OK) {
    // Cannot arm (not initialised): wake the task so the deadline is still checked.
    xTaskNotify(task_, kEventTimer, eSetBits);
  }
}

void Esp32Clock::SetTimer(int64_t deadline_ns) {
  deadline_ns_ = deadline_ns;
  armed_ = true;
  Arm(NowNs());
}

void Esp32Clock::CancelTimer() {
  armed_ = false;
  esp_timer_stop(timer_);
}

void Esp32Clock::DispatchIfDue() {
  if (!armed_) return;
  const int64_t now = NowNs();
  if (now < deadline_ns_) {
    Arm(now);
    return;
  }
  armed_ = false;
  if (sink_ != nullptr) sink_->OnTimer();
}

void Esp32Clock::OnExpiry(void* arg) {
  auto* self = static_cast<Esp32Clock*>(arg);
  xTaskNotify(self->task_, kEventTimer, eSetBits);
}

}  // namespace uwb::esp32
