#include "firmware/sim/device_clock.h"

#include <algorithm>
#include <cmath>

#include "core/time/device_time.h"

namespace uwb::sim {

DeviceClock::DeviceClock(const ClockParams& params) : params_(params), rng_(params.seed) {
  if (params_.drift_step_ps <= 0) params_.drift_step_ps = 1'000'000'000'000;
  const double bound = std::abs(params_.max_abs_ppm);
  segments_.push_back(
      {0, static_cast<long double>(params_.start_ticks), std::clamp(params_.initial_ppm, -bound, bound)});
}

long double DeviceClock::TicksPerPs(double ppm) {
  return static_cast<long double>(kDeviceTicksPerSecond) * 1e-12L * (1.0L + ppm * 1e-6L);
}

void DeviceClock::AddSegment() {
  const Segment& last = segments_.back();
  const int64_t step = params_.drift_step_ps;
  double ppm = last.ppm;
  if (params_.drift_ppm_per_sqrt_s != 0) {
    std::normal_distribution<double> n(0.0, params_.drift_ppm_per_sqrt_s *
                                                std::sqrt(static_cast<double>(step) * 1e-12));
    ppm += n(rng_);
    const double b = std::abs(params_.max_abs_ppm);
    if (b > 0) {
      // Reflect into [-b, b].
      for (int i = 0; i < 4 && (ppm > b || ppm < -b); ++i) ppm = ppm > b ? 2 * b - ppm : -2 * b - ppm;
      ppm = std::clamp(ppm, -b, b);
    }
  }
  segments_.push_back({last.start_ps + step,
                       last.start_ticks + TicksPerPs(last.ppm) * static_cast<long double>(step), ppm});
}

void DeviceClock::ExtendTo(int64_t t_ps) {
  while (segments_.back().start_ps + params_.drift_step_ps <= t_ps) AddSegment();
}

void DeviceClock::ExtendToTicks(long double ticks) {
  for (;;) {
    const Segment& s = segments_.back();
    const long double end = s.start_ticks + TicksPerPs(s.ppm) * static_cast<long double>(params_.drift_step_ps);
    if (end > ticks) return;
    AddSegment();
  }
}

const DeviceClock::Segment& DeviceClock::SegmentAtTime(int64_t t_ps) {
  ExtendTo(t_ps);
  const size_t i = static_cast<size_t>(std::max<int64_t>(t_ps, 0) / params_.drift_step_ps);
  return segments_[std::min(i, segments_.size() - 1)];
}

long double DeviceClock::TicksAt(int64_t t_ps) {
  const Segment& s = SegmentAtTime(t_ps);
  return s.start_ticks + TicksPerPs(s.ppm) * static_cast<long double>(t_ps - s.start_ps);
}

uint64_t DeviceClock::TimestampAt(int64_t t_ps) {
  return WrapDeviceTime(static_cast<uint64_t>(std::floor(TicksAt(t_ps))));
}

int64_t DeviceClock::TimeAtTicks(long double ticks) {
  ExtendToTicks(ticks);
  auto it = std::upper_bound(segments_.begin(), segments_.end(), ticks,
                             [](long double v, const Segment& s) { return v < s.start_ticks; });
  const Segment& s = it == segments_.begin() ? segments_.front() : *(it - 1);
  const long double dt = (ticks - s.start_ticks) / TicksPerPs(s.ppm);
  int64_t t = s.start_ps + static_cast<int64_t>(std::ceil(dt));
  if (t < 0) t = 0;
  return t;
}

double DeviceClock::PpmAt(int64_t t_ps) { return SegmentAtTime(t_ps).ppm; }

int64_t DeviceClock::LocalToTrueDurationPs(int64_t t_ps, double local_s) {
  return static_cast<int64_t>(std::llround(local_s * 1e12 / (1.0 + PpmAt(t_ps) * 1e-6)));
}

}  // namespace uwb::sim
