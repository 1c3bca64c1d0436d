// Test-only: a small deterministic generator of synthetic tag trajectories and DW3000-like range
// logs (seeded std::mt19937), and a runner that feeds them to a TagTracker and measures its error.
// Truth is kept in double whatever Scalar is. Not part of uwb_core; linked into the estimation tests.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "core/estimation/anchor_table.h"
#include "core/estimation/tag_tracker.h"

namespace uwb::testing {

// The five anchors of the seed paper's room (paper-facts.md), ids 0x02..0x06.
std::vector<Eigen::Vector3d> PaperAnchors();
// Fills `table` with `positions` (ids 2, 3, ...). REQUIRES: table empty.
void FillTable(const std::vector<Eigen::Vector3d>& positions, AnchorTable* table);

enum class Motion {
  kStatic,            // stays at start_position
  kWhiteNoiseAccel,   // constant velocity + white acceleration noise (the filter's own model)
  kWaypoints,         // walks the closed polygon `waypoints` at `speed_mps`
};

struct SilentWindow {
  double start_s = 0;
  double end_s = 0;
  uint32_t anchor_mask = 0xFFFFFFFFu;  // bit i: anchor index i silent
};

struct ScenarioConfig {
  uint32_t seed = 1;
  double duration_s = 30;
  double slot_s = 0.02;               // one range every slot, anchors round-robin
  Motion motion = Motion::kStatic;
  Eigen::Vector3d start_position{4, 4, 0};
  double accel_sigma_mps2 = 0.5;      // kWhiteNoiseAccel
  double start_velocity_sigma_mps = 0;  // kWhiteNoiseAccel initial velocity ~ N(0, s^2) per axis
  bool planar = false;                // kWhiteNoiseAccel: keep z constant
  std::vector<Eigen::Vector3d> waypoints;  // kWaypoints
  double speed_mps = 1.2;
  double range_sigma_m = 0.07;        // LOS Gaussian noise
  double los_rx_fp_db_max = 5;        // LOS diagnostics uniform in [0.5, this]
  double outlier_prob = 0;            // gross outliers +outlier_min..max m (diagnostics look LOS)
  double outlier_min_m = 2, outlier_max_m = 10;
  double nlos_prob = 0;               // NLOS: +nlos_min..max m bias, diagnostics nlos_db_min..max
  double nlos_min_m = 0.3, nlos_max_m = 1.5;
  double nlos_db_min = 7, nlos_db_max = 16;
  bool diagnostics = true;            // false: rx_minus_fp_db = NaN
  std::vector<SilentWindow> silences;
  double teleport_at_s = -1;          // < 0: never
  Eigen::Vector3d teleport_offset{5, 0, 0};
};

struct SyntheticRange {
  RangeObservation obs;
  Eigen::Vector3d truth_position;
  Eigen::Vector3d truth_velocity;
  bool outlier = false;
  bool nlos = false;
};

std::vector<SyntheticRange> GenerateScenario(const ScenarioConfig& config,
                                             const std::vector<Eigen::Vector3d>& anchors);

struct RunStats {
  size_t epochs = 0;               // evaluated measurements (after eval_after_s, with a fix)
  size_t epochs_without_fix = 0;   // after eval_after_s
  size_t non_finite = 0;           // states with NaN/Inf
  double rms_error_m = 0;          // 3D (2D in fixed-height mode: z is exact)
  double rms_horizontal_m = 0;
  double max_error_m = 0;
  double mean_nees = 0;            // position NEES, dof = 3 (3D) or 2 (fixed height)
  double frac_within_3sigma = 0;   // every axis |err| <= 3 sqrt(P_ii)
  size_t outliers = 0, outliers_fused = 0;
  size_t nlos = 0, nlos_fused = 0, nlos_rejected = 0, nlos_inflated = 0;
  double first_fix_s = -1;
};

// Feeds every range to `tracker`; evaluates the state after each range whose time is at or after
// eval_after_s and before eval_until_s (< 0: no limit).
RunStats RunScenario(TagTracker* tracker, const std::vector<SyntheticRange>& ranges, double eval_after_s,
                     double eval_until_s = -1);

// Position NEES of one state against the truth (dof 3, or 2 in fixed-height mode).
double PositionNees(const TrackState& s, const Eigen::Vector3d& truth, bool fixed_height);

// Two-sided 95 % bounds of the mean of n chi-square(dof) samples (Wilson-Hilferty).
void ChiSquareMeanBounds95(int dof, int n, double* lo, double* hi);

}  // namespace uwb::testing
