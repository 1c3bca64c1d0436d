// DeviceClock: a board's DW3000 time base as a function of simulated (true) time.
//
// The counter runs at 63.8976 GHz * (1 + ppm(t) * 1e-6) from a random start value. ppm(t) is a
// reflected random walk: it starts at initial_ppm and every drift_step_ps takes a Gaussian step of
// drift_ppm_per_sqrt_s * sqrt(step), kept inside +/-max_abs_ppm; between steps the clock is linear.
// The counter is kept unwrapped in long double (sub-tick precise for days of simulated time); the
// 40-bit register value is its floor modulo 2^40.
//
// Deterministic for a given ClockParams::seed. Not thread-safe (segments are generated lazily).
#pragma once

#include <cstdint>
#include <random>
#include <vector>

namespace uwb::sim {

struct ClockParams {
  double initial_ppm = 0;              // crystal offset at t = 0, ppm (positive = fast)
  double drift_ppm_per_sqrt_s = 0;     // random-walk rate; 0 = constant offset
  double max_abs_ppm = 20;             // the walk reflects at +/- this bound
  int64_t drift_step_ps = 1'000'000'000'000;  // 1 s between offset changes
  uint64_t start_ticks = 0;            // counter value at t = 0 (any 64-bit value, wrapped on read)
  uint64_t seed = 1;
};

class DeviceClock {
 public:
  explicit DeviceClock(const ClockParams& params);

  // Unwrapped counter (ticks, fractional) at simulated time t_ps >= 0.
  long double TicksAt(int64_t t_ps);
  // The 40-bit SYS_TIME register at t_ps.
  uint64_t TimestampAt(int64_t t_ps);
  // Earliest t_ps at which TicksAt(t_ps) >= ticks (ticks must not be before the counter at 0).
  int64_t TimeAtTicks(long double ticks);
  // Crystal offset at t_ps, ppm.
  double PpmAt(int64_t t_ps);
  // Converts a duration of this clock (e.g. a timeout in local microseconds) to simulated ps at t_ps.
  int64_t LocalToTrueDurationPs(int64_t t_ps, double local_s);

 private:
  struct Segment {
    int64_t start_ps;
    long double start_ticks;
    double ppm;
  };
  static long double TicksPerPs(double ppm);
  void ExtendTo(int64_t t_ps);
  void ExtendToTicks(long double ticks);
  void AddSegment();
  const Segment& SegmentAtTime(int64_t t_ps);

  ClockParams params_;
  std::mt19937_64 rng_;
  std::vector<Segment> segments_;
};

}  // namespace uwb::sim
