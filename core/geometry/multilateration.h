// Multilateration: position from ranges to anchors at known positions.
//
// Frame: the site frame, metres, right-handed, z up. Solves with Levenberg-Marquardt (weighted by
// the per-range sigma) in 3D, or in 2D with the tag height known. The solver works in coordinates
// centred on the anchor centroid and scaled by the anchors' RMS spread, so that the float build
// (Scalar = float on a board) loses nothing to large site coordinates. Returns the position, its
// covariance (from the Gauss-Newton normal matrix at the solution, scaled by the range sigmas) and
// the dilution of precision. Degenerate anchor geometry (too few anchors, collinear anchors, all
// anchors coplanar when z is solved, or a normal matrix too ill-conditioned to trust) is reported as a
// non-OK status, never as a confident wrong answer. In 3D the solver also tries the mirror image of
// its answer across the anchors' best-fit plane; when the ranges cannot tell the two apart (nearly
// coplanar anchors, the classic ceiling-mounted layout) it reports kDegenerate, unless a height range
// (MultilaterationOptions::has_height_range) says which side of the plane the tag is on: then
// coplanar anchors give a 3D fix on that side (z is observable from the ranges' elevation as long as
// the tag is well off the plane; near it the normal matrix is ill-conditioned and that is reported).
//
// No heap, no exceptions; inputs are caller-owned arrays read during the call only. Thread-safe.
#pragma once

#include <cstddef>

#include "core/common/scalar.h"
#include "core/common/status.h"

namespace uwb {

struct MultilaterationOptions {
  // Solve only x and y; z is fixed at `fixed_height` (metres).
  bool fixed_height_mode = false;
  Scalar fixed_height = 0;
  // Start point; when `has_initial_guess` is false the solver starts from the linear least-squares
  // solution (differences of squared ranges), or, if that is unusable, from the anchor centroid
  // (with z at fixed_height in 2D mode, and one anchor spread below the anchors' mean height in 3D).
  bool has_initial_guess = false;
  Vector3 initial_guess = Vector3::Zero();
  int max_iterations = 30;
  // Stop when the step is shorter than this, metres.
  Scalar step_tolerance = Scalar(1e-4);
  // Reject geometry whose normal-matrix condition number exceeds this. The float build caps it at
  // 0.01 / epsilon (~8e4): beyond that a float solution carries no information.
  Scalar max_condition_number = Scalar(1e8);
  // Anchors count as collinear (coplanar) when the RMS spread of their second (third) principal axis
  // is below this fraction of the first's.
  Scalar min_anchor_spread_ratio = Scalar(1e-3);
  // 3D only: also solve from the mirror image across the anchors' best-fit plane; if that gives a
  // different position whose chi-square (sum of squared sigma-normalised residuals) is within
  // `mirror_chi2_margin` of the best, the answer is ambiguous -> kDegenerate.
  bool check_mirror_ambiguity = true;
  Scalar mirror_chi2_margin = Scalar(9);
  // 3D only: the height range the tag is known to be in (the site bounds' z range), metres. Anchors
  // that lie (nearly) in one near-horizontal plane, the ceiling-mounted layout, leave z with a mirror
  // ambiguity across that plane; when the whole range lies at least `height_side_margin_m` below (or
  // above) the anchors' mean height, the tag is solved on that side and a mirror outside the range
  // (by more than the margin) is no ambiguity. A range that reaches the plane resolves nothing.
  bool has_height_range = false;
  Scalar z_min_m = 0;
  Scalar z_max_m = 0;
  Scalar height_side_margin_m = Scalar(0.3);
};

struct MultilaterationInput {
  const Vector3* anchor_positions = nullptr;  // n positions, site frame, metres
  const Scalar* ranges_m = nullptr;           // n measured ranges, metres
  const Scalar* sigmas_m = nullptr;           // n range sigmas, metres; null = all `default_sigma_m`
  size_t count = 0;
  Scalar default_sigma_m = Scalar(0.1);
};

struct DilutionOfPrecision {
  Scalar gdop = 0;  // sqrt(trace) of the unit-sigma position covariance (== pdop here: no clock term)
  Scalar pdop = 0;
  Scalar hdop = 0;  // horizontal part
  Scalar vdop = 0;  // vertical part (0 in fixed-height mode)
};

struct MultilaterationSolution {
  Vector3 position = Vector3::Zero();     // site frame, metres
  Matrix3 covariance = Matrix3::Zero();   // m^2; z row/column zero in fixed-height mode
  DilutionOfPrecision dop;
  Scalar rms_residual_m = 0;              // RMS of (measured - predicted range)
  int iterations = 0;
};

// Status codes: kInvalidArgument (null arrays, non-finite or negative range, sigma <= 0, non-finite
// anchor or option),
// kDegenerate (too few anchors: 3D needs >= 4 not coplanar, 2D >= 3 not collinear in xy; collinear;
// coplanar in 3D; mirror ambiguity; ill-conditioned at the solution),
// kNotConverged (iteration limit reached without meeting step_tolerance).
Result<MultilaterationSolution> Multilaterate(const MultilaterationInput& input,
                                               const MultilaterationOptions& options);

// DOP of a tag at `position` seen by the given anchors (unit range sigma), as used by the planning
// heatmap. Returns kDegenerate where the geometry gives no fix (same anchor checks and default
// thresholds as Multilaterate; anchors closer than 1 mm to `position` are skipped). In fixed-height
// mode only x and y count (vdop = 0).
Result<DilutionOfPrecision> ComputeDop(const Vector3* anchor_positions, size_t count,
                                       const Vector3& position, bool fixed_height_mode);

}  // namespace uwb
