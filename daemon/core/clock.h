// Clock: where the gateway core gets the time. The core's parts never read a clock themselves; every
// event they handle carries a `Now`, taken once per event batch by whoever drives them (the asio
// wiring in daemon/ingest/gateway.cpp reads SystemClock; tests/gateway/gateway_harness.h a FakeClock
// the test moves by hand).
//
// Two time bases, never mixed:
//   mono_ns  monotonic nanoseconds (CLOCK_MONOTONIC): every timer, rate, retry, expiry and window.
//   wall_ns  wall-clock nanoseconds since the Unix epoch (CLOCK_REALTIME): only what is stored or
//            shown as a date (last seen, history pruning, the cross-check's age of a tag report).
// A wall clock that jumps (NTP step, operator) therefore never fires or stalls a timer.
// Thread-safety: SystemClock is stateless and thread-safe.
#pragma once

#include <cstdint>

namespace uwb {

struct Now {
  int64_t mono_ns = 0;
  int64_t wall_ns = 0;
  int64_t wall_ms() const { return wall_ns / 1'000'000; }
};

class Clock {
 public:
  virtual ~Clock() = default;
  virtual Now now() const = 0;
};

class SystemClock final : public Clock {
 public:
  Now now() const override;
};

}  // namespace uwb
