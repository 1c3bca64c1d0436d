// TagMotion: where a simulated tag is at simulated time t (the ground truth).
//
//   kStatic      stays at points[0].
//   kWaypoints   walks points[0] -> points[1] -> ... at speed_mps; with loop it returns to
//                points[0] and repeats, otherwise it stops at the last point.
//   kStops       rests dwell_s at each point in turn (jumping between them), then repeats.
//   kRandomWalk  random-waypoint walk inside [box_min, box_max] at speed_mps, legs drawn from
//                a generator seeded with `seed` (the same seed gives the same path).
//   kStopAndGo   rests at points[0], walks to points[1] at speed_mps, rests there, and so on;
//                with loop it walks back to points[0] and repeats, otherwise it stays at the last
//                point. The rest at point i lasts dwells_s[i] (or dwell_s when dwells_s is empty;
//                0: walk through without stopping) plus, for a rest > 0, a time uniform in
//                [0, dwell_jitter_s] drawn from a generator seeded with `seed`.
// Positions in metres, site frame. Not thread-safe (random-walk legs are generated lazily);
// t must be >= 0 (earlier times give the start position).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

namespace uwb::sim {

enum class MotionKind : uint8_t { kStatic, kWaypoints, kStops, kRandomWalk, kStopAndGo };

struct MotionSpec {
  MotionKind kind = MotionKind::kStatic;
  std::vector<Eigen::Vector3d> points;  // kStatic, kWaypoints, kStops, kStopAndGo
  double speed_mps = 1.0;               // kWaypoints, kRandomWalk, kStopAndGo
  bool loop = true;                     // kWaypoints, kStopAndGo
  double dwell_s = 10.0;                // kStops, kStopAndGo
  std::vector<double> dwells_s;         // kStopAndGo: per point (empty: dwell_s at every point)
  double dwell_jitter_s = 0;            // kStopAndGo: random extra per rest
  Eigen::Vector3d box_min{0, 0, 0}, box_max{0, 0, 0};  // kRandomWalk
  uint64_t seed = 1;                    // kRandomWalk, kStopAndGo
};

class TagMotion {
 public:
  explicit TagMotion(MotionSpec spec);
  Eigen::Vector3d PositionAt(double t_s);
  const MotionSpec& spec() const { return spec_; }

 private:
  Eigen::Vector3d AlongPath(double t_s) const;
  Eigen::Vector3d RandomWalk(double t_s);
  Eigen::Vector3d StopAndGo(double t_s);
  // Interpolates the knots walk_[i] at times walk_t_[i] (increasing) at t_s inside them.
  Eigen::Vector3d BetweenKnots(double t_s) const;

  MotionSpec spec_;
  std::vector<double> cumulative_m_;  // kWaypoints: distance at each point along the path
  std::mt19937_64 rng_;
  std::vector<Eigen::Vector3d> walk_;  // kRandomWalk, kStopAndGo: leg ends
  std::vector<double> walk_t_;         // time at each leg end
  size_t next_stop_ = 1;               // kStopAndGo: index (unwrapped) of the next point to walk to
  bool stopped_for_good_ = false;      // kStopAndGo without loop: at the last point
};

}  // namespace uwb::sim
