// SiteRf: the gateway's expectation of the radio channel of a site, for planning (which anchors a
// tag can hear in line of sight, which tags may share a TDMA slot, where to mount anchors).
//
// Geometry (site frame, metres):
//   RfWall      a straight wall on the floor plan from `a` to `b`, spanning z in [0, height_m];
//   RfObstacle  a prism: a floor polygon (3..16 vertices, either winding) extruded over
//               z in [z_min_m, z_max_m] (racks, shelving, machines).
// A straight link p -> q is blocked by every wall it crosses and every obstacle it passes through;
// each blocker costs its attenuation_db. Line of sight = no blocker.
//
// Link budget (RfModel): received power of a link
//   rx_dbm = tx_power_dbm - path_loss_1m_db - 10 path_loss_exponent log10(max(d, 1 m)) - sum(att)
// with the defaults of the simulator's ChannelParams (free space, channel 5), so a plan made here
// is checked by the simulation (firmware/sim/propagation.h models the same terms plus fading).
//   Heard(p, q)     rx_dbm >= sensitivity_dbm + planning_margin_db (a usable ranging link).
//   Disturbs(p, q)  rx_dbm >= interference_floor_dbm - planning_margin_db (the frame may disturb
//                   another frame at q; below it, it is provably harmless).
//   Captures(want, interferer)  with capture enabled, a wanted frame at `want` dBm survives a sum
//                   of interferers at `interferer` dBm when want - interferer >= capture_margin_db
//                   + planning_margin_db.
// Units: metres, dBm, dB. Value type; const methods are thread-safe.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace uwb {

struct RfWall {
  Eigen::Vector2d a{0, 0}, b{0, 0};
  double height_m = 3.0;
  double attenuation_db = 6.0;
};

struct RfObstacle {
  std::vector<Eigen::Vector2d> footprint;  // 3..16 vertices
  double z_min_m = 0, z_max_m = 3.0;
  double attenuation_db = 10.0;
};

struct RfModel {
  double tx_power_dbm = -14.3;
  double path_loss_1m_db = 48.7;
  double path_loss_exponent = 2.0;
  double sensitivity_dbm = -94.0;
  double interference_floor_dbm = -104.0;
  bool capture = false;
  double capture_margin_db = 10.0;
  double planning_margin_db = 6.0;  // safety margin on every planning decision
};

// One link in one pass over the blockers.
struct RfLink {
  int blockers = 0;
  double attenuation_db = 0;
  double rx_dbm = 0;
};

class SiteRf {
 public:
  SiteRf() = default;
  SiteRf(RfModel model, std::vector<RfWall> walls, std::vector<RfObstacle> obstacles);

  // kInvalidArgument naming the wall/obstacle and the problem (non-finite value, zero-length
  // wall, height <= 0, footprint not 3..16 vertices, z_min > z_max, negative attenuation).
  Status Validate() const;

  const RfModel& model() const { return model_; }
  const std::vector<RfWall>& walls() const { return walls_; }
  const std::vector<RfObstacle>& obstacles() const { return obstacles_; }

  // Number of walls and obstacles the straight link p -> q passes.
  int Blockers(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;
  bool LineOfSight(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const { return Blockers(p, q) == 0; }
  // Sum of the blockers' attenuation, dB.
  double AttenuationDb(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;
  // Mean received power of the link, dBm (see the header comment).
  double RxPowerDbm(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;
  // Free-space part only, for a distance (m).
  double RxPowerAtDistanceDbm(double distance_m) const;

  // Blockers, attenuation and received power of p -> q in one pass (= Blockers, AttenuationDb,
  // RxPowerDbm).
  RfLink Link(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;

  // Bounds over every link between a point within rp (horizontally) of p and a point within rq of
  // q (at the z of p and q; rp = rq = 0: the link p -> q itself), for planning with position
  // uncertainty:
  //   StrongestRxDbm  an upper bound: free space at max(|p - q| - rp - rq, 1 m) minus only the
  //                   blockers that block every such link. That a wall, or an obstacle with a convex
  //                   footprint, blocks them all is proved by the 4 x 4 links between the corners
  //                   of the squares of half-side rp and rq (the set of points whose link to a
  //                   point crosses a convex blocker is convex); non-convex obstacles never count.
  //   WeakestRxDbm    free space at |p - q| + rp + rq minus every blocker on a link from the centre
  //                   or a corner of either square (a planning estimate of the weakest, not a bound:
  //                   a small blocker between the corners can be missed).
  double StrongestRxDbm(const Eigen::Vector3d& p, double rp, const Eigen::Vector3d& q, double rq) const;
  double WeakestRxDbm(const Eigen::Vector3d& p, double rp, const Eigen::Vector3d& q, double rq) const;
  // The thresholds of Heard / Disturbs on a power (dBm) instead of a link.
  bool HeardDbm(double rx_dbm) const { return rx_dbm >= model_.sensitivity_dbm + model_.planning_margin_db; }
  bool DisturbsDbm(double rx_dbm) const {
    return rx_dbm >= model_.interference_floor_dbm - model_.planning_margin_db;
  }

  bool Heard(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;
  bool Disturbs(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;
  bool Captures(double want_dbm, double interference_dbm) const;

 private:
  // The link p -> q may cross obstacle i (its footprint's bounding box meets the link's).
  bool MayCross(size_t i, const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;

  RfModel model_;
  std::vector<RfWall> walls_;
  std::vector<RfObstacle> obstacles_;
  std::vector<std::array<double, 6>> boxes_;  // per obstacle: x/y min, x/y max, z min, z max
};

// True if the segment p -> q crosses the wall (2-D intersection, z at the crossing in [0, height]).
bool CrossesWall(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const RfWall& w);
// True if the segment p -> q passes through the obstacle's prism (or starts or ends inside it).
bool CrossesObstacle(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const RfObstacle& o);

// Sum of powers in dBm (for interference sums): 10 log10(sum 10^(x/10)); -inf for none.
double SumDbm(const std::vector<double>& dbm);

}  // namespace uwb
