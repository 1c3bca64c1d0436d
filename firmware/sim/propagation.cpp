#include "firmware/sim/propagation.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace uwb::sim {

uint64_t Mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

namespace {

// Where along p->q (t in [0, 1]) the segment crosses the wall; false if it does not.
bool WallCrossing(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Wall& w, double* t_out) {
  const Eigen::Vector2d r = (q - p).head<2>();
  const Eigen::Vector2d s = w.b - w.a;
  const double denom = r.x() * s.y() - r.y() * s.x();
  if (std::abs(denom) < 1e-12) return false;  // parallel: grazing does not count
  const Eigen::Vector2d ap = w.a - p.head<2>();
  const double t = (ap.x() * s.y() - ap.y() * s.x()) / denom;  // along the link
  const double u = (ap.x() * r.y() - ap.y() * r.x()) / denom;  // along the wall
  if (t < 0 || t > 1 || u < 0 || u > 1) return false;
  const double z = p.z() + t * (q.z() - p.z());
  if (!(z >= 0 && z <= w.height_m)) return false;
  *t_out = t;
  return true;
}

// The part [t0, t1] of p->q inside the box; false if none.
bool BoxChord(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Box& b, double* t0_out,
              double* t1_out) {
  double t0 = 0, t1 = 1;
  const Eigen::Vector3d d = q - p;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      if (p[i] < b.min[i] || p[i] > b.max[i]) return false;
      continue;
    }
    double ta = (b.min[i] - p[i]) / d[i];
    double tb = (b.max[i] - p[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  *t0_out = t0;
  *t1_out = t1;
  return true;
}

double Unit(uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }  // [0, 1)

}  // namespace

bool SegmentCrossesWall(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Wall& w) {
  double t = 0;
  return WallCrossing(p, q, w, &t);
}

bool SegmentCrossesBox(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Box& b) {
  double t0 = 0, t1 = 0;
  return BoxChord(p, q, b, &t0, &t1);
}

double SmoothField01(uint64_t seed, const Eigen::Vector3d& x, double corr_m) {
  constexpr int kFeatures = 16;
  constexpr double kTwoPi = 6.283185307179586;
  const Eigen::Vector3d xs = x / corr_m;
  double f = 0;
  for (int k = 0; k < kFeatures; ++k) {
    const uint64_t h = Mix64(seed ^ Mix64(0xF1E1Dull + static_cast<uint64_t>(k)));
    Eigen::Vector3d w;  // ~ N(0, I): Box-Muller from hashed uniforms
    for (int i = 0; i < 3; ++i) {
      const double u1 = 1.0 - Unit(Mix64(h + 2 * static_cast<uint64_t>(i) + 1));  // (0, 1]
      const double u2 = Unit(Mix64(h + 2 * static_cast<uint64_t>(i) + 2));
      w[i] = std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
    }
    const double phase = kTwoPi * Unit(Mix64(h + 7));
    f += std::cos(w.dot(xs) + phase);
  }
  f *= std::sqrt(2.0 / kFeatures);
  return 0.5 * std::erfc(-f / std::sqrt(2.0));  // standard normal CDF
}

Propagation::Propagation(const ChannelParams& params, std::vector<Wall> walls,
                         std::vector<Box> boxes, uint64_t seed)
    : params_(params), walls_(std::move(walls)), boxes_(std::move(boxes)), seed_(seed) {}

double Propagation::BiasFor(uint64_t obstacle, uint32_t a, uint32_t b, const ObstacleRf& rf,
                            const Eigen::Vector3d& at) const {
  const uint64_t lo = std::min(a, b), hi = std::max(a, b);
  const uint64_t h = Mix64(seed_ ^ Mix64(obstacle ^ Mix64((lo << 32) | hi)));
  const double u = rf.bias_corr_m > 0 ? SmoothField01(h, at, rf.bias_corr_m) : Unit(h);
  return rf.bias_min_m + u * (rf.bias_max_m - rf.bias_min_m);
}

Link Propagation::Evaluate(const Eigen::Vector3d& tx, const Eigen::Vector3d& rx, uint32_t tx_id,
                           uint32_t rx_id, uint8_t channel) const {
  Link link;
  link.distance_m = (rx - tx).norm();
  const double d = std::max(link.distance_m, 0.1);
  const double pl = params_.path_loss_1m_db + (channel == 9 ? 1.8 : 0.0) +
                    10.0 * params_.path_loss_exponent * std::log10(d);
  double att = 0, fp_att = 0;
  for (size_t i = 0; i < walls_.size(); ++i) {
    double t = 0;
    if (!WallCrossing(tx, rx, walls_[i], &t)) continue;
    ++link.obstacles;
    att += walls_[i].rf.attenuation_db;
    fp_att += walls_[i].rf.attenuation_db + walls_[i].rf.fp_extra_db;
    link.nlos_bias_m += BiasFor(i, tx_id, rx_id, walls_[i].rf, tx + t * (rx - tx));
  }
  for (size_t i = 0; i < boxes_.size(); ++i) {
    double t0 = 0, t1 = 0;
    if (!BoxChord(tx, rx, boxes_[i], &t0, &t1)) continue;
    ++link.obstacles;
    att += boxes_[i].rf.attenuation_db;
    fp_att += boxes_[i].rf.attenuation_db + boxes_[i].rf.fp_extra_db;
    link.nlos_bias_m += BiasFor((uint64_t{1} << 40) + i, tx_id, rx_id, boxes_[i].rf,
                                tx + 0.5 * (t0 + t1) * (rx - tx));
  }
  link.rx_dbm = params_.tx_power_dbm - pl - att;
  link.fp_dbm = params_.tx_power_dbm - pl - fp_att - params_.los_fp_gap_db;
  return link;
}

double Propagation::PacketErrorRate(double rx_dbm) const {
  const double slope = std::max(params_.per_slope_db, 1e-3);
  return 1.0 / (1.0 + std::exp((rx_dbm - params_.sensitivity_dbm) / slope));
}

bool Propagation::Detectable(double rx_dbm) const {
  return rx_dbm >= params_.sensitivity_dbm - params_.detect_margin_db &&
         rx_dbm >= params_.interference_floor_dbm;
}

}  // namespace uwb::sim
