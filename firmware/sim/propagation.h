// Propagation: what the radio channel does to a frame between two antennas.
//
// Deterministic part (Evaluate): log-distance path loss, walls (2D segments from the floor up to a
// height) and boxes (axis-aligned obstacles, e.g. racks) crossed by the straight line between the
// antennas. Each obstacle crossed attenuates the total power by attenuation_db and the first path by
// attenuation_db + fp_extra_db (so rx - fp grows from los_fp_gap_db in LOS to > 10 dB behind a
// wall) and delays the first path by an NLOS bias in [bias_min_m, bias_max_m] (always long):
//   bias_corr_m = 0  drawn once per (obstacle, pair of boards): stable for a link, different
//                    between links, the same both ways;
//   bias_corr_m > 0  a smooth deterministic random field over the point where the link crosses
//                    the obstacle (walls: the crossing point; boxes: the middle of the chord),
//                    drawn per (obstacle, pair of boards), with correlation length bias_corr_m:
//                    the bias changes smoothly as the tag moves, the same both ways.
// Random part (applied by the Medium per frame): fading, timestamp noise, gross outliers,
// diagnostic noise, PER.
//
// Units: metres, dBm, dB. Thread-safe after construction (const methods only).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "firmware/hal/radio.h"

namespace uwb::sim {

struct ObstacleRf {
  double attenuation_db = 6.0;  // total received power loss per crossing
  double fp_extra_db = 8.0;     // additional first-path loss per crossing
  double bias_min_m = 0.1;      // NLOS range bias per crossing, in [min, max] (see above)
  double bias_max_m = 0.5;
  double bias_corr_m = 0;       // 0: one bias per link; > 0: correlation length of the bias field, m
};

struct Wall {
  Eigen::Vector2d a{0, 0}, b{0, 0};  // ends on the floor plan, m
  double height_m = 3.0;             // the wall spans z in [0, height_m]
  ObstacleRf rf;
};

struct Box {
  Eigen::Vector3d min{0, 0, 0}, max{0, 0, 0};  // m
  ObstacleRf rf;
};

struct ChannelParams {
  double tx_power_dbm = -14.3;        // -41.3 dBm/MHz over 500 MHz
  double path_loss_1m_db = 48.7;      // free space at 1 m, 6.5 GHz (channel 5); +1.8 dB on channel 9
  double path_loss_exponent = 2.0;
  // Standard deviation of an SS-TWR range from timestamp noise, m. Each RX timestamp gets
  // sqrt(2) times this (as one-way time), so (t_a - t_b)/2 of two shows this value.
  double range_noise_m = 0.03;
  bool power_bias = true;             // add core PowerRangeBiasM(rx_dbm) to the first path
  double los_fp_gap_db = 3.0;         // rx - fp in line of sight
  double fading_db = 1.0;             // per-frame Gaussian power variation (both rx and fp)
  double diag_noise_db = 0.5;         // noise on the reported rx_dbm / fp_dbm
  double clock_offset_noise_ppm = 0.03;
  // Packet error rate = 1 / (1 + exp((rx_dbm - sensitivity_dbm) / per_slope_db)); a preamble is
  // detected (frame visible at all, kReceiveFailed possible) above sensitivity - detect_margin.
  double sensitivity_dbm = -94.0;
  double per_slope_db = 1.0;
  double detect_margin_db = 3.0;
  // Frames weaker than this neither get detected nor disturb other frames.
  double interference_floor_dbm = -104.0;
  // Capture: a frame the receiver locked on survives an overlap if it is at least capture_margin_db
  // above the summed power of the overlapping frames. Off: every overlap loses both frames.
  bool capture = false;
  double capture_margin_db = 10.0;
  // Gross range outliers (module glitches, not NLOS): this fraction of the receptions at a
  // ranging initiator (SimRadioParams::initiator, the tags) gets its RX timestamp shifted so that
  // the range built from it is off by a magnitude uniform in [outlier_min_m, outlier_max_m],
  // longer or shorter with equal chance (a shorter one never below a zero range). Every TWR method
  // uses exactly one timestamped reception at the initiator per range (the response) with weight
  // 1/2, so this is the fraction of ranges. Powers are untouched (rx - fp keeps its LOS gap).
  double outlier_rate = 0;
  double outlier_min_m = 0.5;
  double outlier_max_m = 3.0;
};

// Deterministic properties of one link at one geometry.
struct Link {
  double distance_m = 0;
  double rx_dbm = 0;        // mean received power
  double fp_dbm = 0;        // mean first-path power
  int obstacles = 0;        // walls + boxes crossed
  double nlos_bias_m = 0;   // sum of the obstacles' biases
};

class Propagation {
 public:
  Propagation(const ChannelParams& params, std::vector<Wall> walls, std::vector<Box> boxes,
              uint64_t seed);

  const ChannelParams& params() const { return params_; }

  // Link from the antenna at `tx` to the antenna at `rx` (m) of boards tx_id and rx_id on `channel`.
  Link Evaluate(const Eigen::Vector3d& tx, const Eigen::Vector3d& rx, uint32_t tx_id,
                uint32_t rx_id, uint8_t channel) const;

  // Probability that a detected frame at rx_dbm fails to decode.
  double PacketErrorRate(double rx_dbm) const;
  bool Detectable(double rx_dbm) const;

 private:
  // Bias of obstacle `obstacle` for the link of boards a and b crossing it at `at` (site frame, m).
  double BiasFor(uint64_t obstacle, uint32_t a, uint32_t b, const ObstacleRf& rf,
                 const Eigen::Vector3d& at) const;

  ChannelParams params_;
  std::vector<Wall> walls_;
  std::vector<Box> boxes_;
  uint64_t seed_;
};

// True if the segment p->q crosses the wall (2D intersection with z inside [0, height]).
bool SegmentCrossesWall(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Wall& w);
// True if the segment p->q passes through (or starts/ends inside) the box.
bool SegmentCrossesBox(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Box& b);

// splitmix64: the simulator's stateless hash for deriving seeds.
uint64_t Mix64(uint64_t x);

// A smooth deterministic random field in [0, 1]: Phi(f(x / corr_m)), f a sum of random Fourier
// features of a unit squared-exponential Gaussian process drawn from `seed` (about N(0, 1) at any
// point, correlation exp(-d^2 / (2 corr_m^2)) between points d apart), so the value is about
// uniform in [0, 1] and continuous in x. corr_m > 0.
double SmoothField01(uint64_t seed, const Eigen::Vector3d& x, double corr_m);

}  // namespace uwb::sim
