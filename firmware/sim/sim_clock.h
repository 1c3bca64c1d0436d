// SimClock: hal::Clock on the simulator's virtual time.
//
// NowNs() is the simulated time in ns (boot = start of the run, plus boot_offset_ns). The timer is
// an event on the EventQueue; its expiry calls the TimerSink from the simulation thread.
// The SimClock must outlive the queue's run (or CancelTimer() first).
#pragma once

#include <cstdint>

#include "firmware/hal/clock.h"
#include "firmware/sim/event_queue.h"

namespace uwb::sim {

class SimClock final : public hal::Clock {
 public:
  explicit SimClock(EventQueue& queue, int64_t boot_offset_ns = 0)
      : queue_(queue), boot_offset_ns_(boot_offset_ns) {}
  ~SimClock() override { CancelTimer(); }
  SimClock(const SimClock&) = delete;
  SimClock& operator=(const SimClock&) = delete;

  int64_t NowNs() const override { return queue_.now_ps() / kPsPerNs + boot_offset_ns_; }
  void SetTimerSink(hal::TimerSink* sink) override { sink_ = sink; }
  void SetTimer(int64_t deadline_ns) override;
  void CancelTimer() override;
  bool timer_armed() const { return pending_ != 0; }

 private:
  EventQueue& queue_;
  int64_t boot_offset_ns_;
  hal::TimerSink* sink_ = nullptr;
  EventQueue::EventId pending_ = 0;
};

}  // namespace uwb::sim
