#include "firmware/sim/motion.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace uwb::sim {

TagMotion::TagMotion(MotionSpec spec) : spec_(std::move(spec)), rng_(spec_.seed) {
  if (spec_.points.empty()) spec_.points.push_back(Eigen::Vector3d::Zero());
  if (spec_.kind == MotionKind::kWaypoints) {
    cumulative_m_.push_back(0);
    for (size_t i = 1; i < spec_.points.size(); ++i) {
      cumulative_m_.push_back(cumulative_m_.back() + (spec_.points[i] - spec_.points[i - 1]).norm());
    }
    if (spec_.loop) {
      cumulative_m_.push_back(cumulative_m_.back() + (spec_.points.front() - spec_.points.back()).norm());
    }
  }
  if (spec_.kind == MotionKind::kRandomWalk) {
    walk_.push_back((spec_.box_min + spec_.box_max) / 2);
    walk_t_.push_back(0);
  }
  if (spec_.kind == MotionKind::kStopAndGo) {
    walk_.push_back(spec_.points.front());
    walk_t_.push_back(0);
    // A lap that takes no time (one place, no rests) would never advance: stay put.
    double lap_s = 0;
    const size_t n = spec_.points.size();
    for (size_t i = 0; i < n; ++i) {
      lap_s += i < spec_.dwells_s.size() ? spec_.dwells_s[i] : spec_.dwell_s;
      lap_s += (spec_.points[(i + 1) % n] - spec_.points[i]).norm() / std::max(spec_.speed_mps, 1e-6);
    }
    if (lap_s < 1e-3) stopped_for_good_ = true;
  }
}

Eigen::Vector3d TagMotion::PositionAt(double t_s) {
  if (t_s < 0) t_s = 0;
  switch (spec_.kind) {
    case MotionKind::kStatic:
      return spec_.points.front();
    case MotionKind::kStops: {
      const double dwell = std::max(spec_.dwell_s, 1e-9);
      const auto i = static_cast<size_t>(std::floor(t_s / dwell)) % spec_.points.size();
      return spec_.points[i];
    }
    case MotionKind::kWaypoints:
      return AlongPath(t_s);
    case MotionKind::kRandomWalk:
      return RandomWalk(t_s);
    case MotionKind::kStopAndGo:
      return StopAndGo(t_s);
  }
  return spec_.points.front();
}

Eigen::Vector3d TagMotion::AlongPath(double t_s) const {
  const double total = cumulative_m_.back();
  if (total <= 0 || spec_.speed_mps <= 0) return spec_.points.front();
  double s = t_s * spec_.speed_mps;
  if (spec_.loop) {
    s = std::fmod(s, total);
  } else if (s >= total) {
    return spec_.points.back();
  }
  const size_t n = spec_.points.size();
  const auto it = std::upper_bound(cumulative_m_.begin(), cumulative_m_.end(), s);
  const size_t i = static_cast<size_t>(std::max<std::ptrdiff_t>(it - cumulative_m_.begin() - 1, 0));
  const Eigen::Vector3d& a = spec_.points[i % n];
  const Eigen::Vector3d& b = spec_.points[(i + 1) % n];
  const double len = cumulative_m_[i + 1] - cumulative_m_[i];
  return len > 0 ? Eigen::Vector3d(a + (b - a) * ((s - cumulative_m_[i]) / len)) : a;
}

Eigen::Vector3d TagMotion::RandomWalk(double t_s) {
  const double speed = std::max(spec_.speed_mps, 1e-6);
  while (walk_t_.back() <= t_s) {
    Eigen::Vector3d next;
    for (int k = 0; k < 3; ++k) {
      std::uniform_real_distribution<double> u(spec_.box_min[k], std::max(spec_.box_max[k], spec_.box_min[k]));
      next[k] = u(rng_);
    }
    const double leg = (next - walk_.back()).norm();
    walk_t_.push_back(walk_t_.back() + std::max(leg / speed, 1e-3));
    walk_.push_back(next);
  }
  return BetweenKnots(t_s);
}

Eigen::Vector3d TagMotion::StopAndGo(double t_s) {
  const double speed = std::max(spec_.speed_mps, 1e-6);
  const size_t n = spec_.points.size();
  while (walk_t_.back() <= t_s && !stopped_for_good_) {
    const size_t at = (next_stop_ - 1) % n;  // the point the tag is at
    double dwell = at < spec_.dwells_s.size() ? spec_.dwells_s[at] : spec_.dwell_s;
    if (dwell > 0 && spec_.dwell_jitter_s > 0) {
      dwell += std::uniform_real_distribution<double>(0.0, spec_.dwell_jitter_s)(rng_);
    }
    const Eigen::Vector3d here = walk_.back();
    if (dwell > 0) {
      walk_t_.push_back(walk_t_.back() + dwell);
      walk_.push_back(here);
    }
    if (next_stop_ >= n && !spec_.loop) {
      stopped_for_good_ = true;
      break;
    }
    const Eigen::Vector3d& next = spec_.points[next_stop_++ % n];
    walk_t_.push_back(walk_t_.back() + std::max((next - here).norm() / speed, 1e-9));
    walk_.push_back(next);
  }
  if (t_s >= walk_t_.back()) return walk_.back();
  return BetweenKnots(t_s);
}

Eigen::Vector3d TagMotion::BetweenKnots(double t_s) const {
  const auto it = std::upper_bound(walk_t_.begin(), walk_t_.end(), t_s);
  const size_t j = static_cast<size_t>(it - walk_t_.begin());  // >= 1
  const double f = (t_s - walk_t_[j - 1]) / (walk_t_[j] - walk_t_[j - 1]);
  return walk_[j - 1] + (walk_[j] - walk_[j - 1]) * f;
}

}  // namespace uwb::sim
