// hal::Clock: monotonic time and the one timer the firmware's event loop needs.
//
// The firmware's state machines return "the next timeout"; the platform arms the timer with it and
// delivers hal::RadioEvent::kTimeout to the firmware when it expires. One timer per clock: a new
// SetTimer() replaces the previous deadline.
//
// Threading: one execution context (as hal::Radio); the TimerSink is called from it, never
// concurrently. No allocation, no blocking.
#pragma once

#include <cstdint>

namespace uwb::hal {

class TimerSink {
 public:
  virtual void OnTimer() = 0;

 protected:
  ~TimerSink() = default;
};

class Clock {
 public:
  virtual ~Clock() = default;

  // Monotonic time since an arbitrary origin (boot), nanoseconds. Never decreases.
  virtual int64_t NowNs() const = 0;

  // Receiver of timer expiries; may be null. Not owned, must outlive the clock or be cleared.
  virtual void SetTimerSink(TimerSink* sink) = 0;
  // Arms the timer to fire once at NowNs() >= deadline_ns (a deadline in the past fires as soon as
  // possible, never from inside this call). Replaces any armed deadline.
  virtual void SetTimer(int64_t deadline_ns) = 0;
  // Disarms the timer; no expiry is delivered afterwards until the next SetTimer().
  virtual void CancelTimer() = 0;
};

}  // namespace uwb::hal
