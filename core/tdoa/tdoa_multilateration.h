// TDoA multilateration: position from the arrival times of one blink at N anchors.
//
// Model: anchor i (site frame position a_i, metres) received the blink at reference time t_i
// (ClockSync::ToReference); in metres, rho_i = c * (t_i - t_origin) for any common origin. Then
//   rho_i = |p - a_i| + b + noise_i,   noise_i ~ N(0, sigma_i^2),
// where p is the tag position and b = c * (t_emit - t_origin) the unknown emission time, solved as
// a nuisance state (equivalent to differencing against a reference anchor, but keeps the noise of
// each arrival independent, so weights and the Huber option act per arrival). Unknowns: D + 1
// (D = 3, or D = 2 with the tag height fixed); N >= D + 1 arrivals needed, N >= D + 2 for the
// closed-form start.
//
// Solver: as core/geometry/multilateration.h, in coordinates centred on the anchor centroid and
// scaled by the anchors' RMS spread (the rho are shifted by their mean), so the float build keeps its
// precision. Start: the linear closed form (unknowns p, b, b^2 - |p|^2; in 3D with coplanar anchors
// the horizontal form and the height from b^2 - |xy|^2 - w on the height range's side), or the
// caller's guess (e.g. the last fix), or the centroid. Then weighted Levenberg-Marquardt on (p, b),
// optionally with Huber weights (an NLOS arrival is late: a large positive residual is downweighted
// instead of pulling the fix). Covariance of p from the Schur complement of the (p, b) information
// matrix; DOP from the same at unit sigma. 3D: coplanar anchors (ceiling mounted) need a height range
// on one side of their plane (else kDegenerate, as multilateration); a solution outside the height
// range restarts from its mirror image. A descent that does not converge, or ends with a chi-square
// far above its degrees of freedom, is retried from the first-heard anchor (pulled a tenth towards
// the centroid) and from the centroid; the best converged answer is kept.
//
// No heap, no exceptions; input arrays are caller-owned, read during the call only. Thread-safe.
#pragma once

#include <cstddef>

#include "core/common/scalar.h"
#include "core/common/status.h"
#include "core/geometry/multilateration.h"  // DilutionOfPrecision

namespace uwb {

struct TdoaOptions {
  // Solve only x and y; z fixed at `fixed_height` (metres).
  bool fixed_height_mode = false;
  Scalar fixed_height = 0;
  // Start point (site frame, metres), e.g. the tag's last fix; otherwise the closed form.
  bool has_initial_guess = false;
  Vector3 initial_guess = Vector3::Zero();
  int max_iterations = 30;
  Scalar step_tolerance = Scalar(1e-4);  // metres
  Scalar max_condition_number = Scalar(1e8);
  Scalar min_anchor_spread_ratio = Scalar(1e-3);
  // 3D: the tag's height range (the site bounds' z range), metres; resolves the mirror ambiguity
  // of coplanar anchors when it lies on one side of their plane (by height_side_margin_m).
  bool has_height_range = false;
  Scalar z_min_m = 0;
  Scalar z_max_m = 0;
  Scalar height_side_margin_m = Scalar(0.3);
  // Huber loss: residuals beyond huber_k sigma get weight huber_k / |r / sigma|.
  bool robust = false;
  Scalar huber_k = Scalar(2.5);
};

struct TdoaInput {
  const Vector3* anchor_positions = nullptr;  // n positions, site frame, metres
  const Scalar* arrivals_m = nullptr;         // n arrival times in metres (c * t), common origin;
                                              // keep |values| < 1e4 m (subtract the first arrival)
  const Scalar* sigmas_m = nullptr;           // n sigmas, metres; null = all default_sigma_m
  size_t count = 0;
  Scalar default_sigma_m = Scalar(0.05);
};

struct TdoaSolution {
  Vector3 position = Vector3::Zero();    // site frame, metres (z = fixed_height in 2D)
  Matrix3 covariance = Matrix3::Zero();  // m^2, emission time marginalised; z row/col 0 in 2D
  DilutionOfPrecision dop;               // unit sigma, emission time marginalised (gdop includes it)
  Scalar emission_m = 0;                 // b: emission time in metres on the arrivals' origin
  Scalar emission_sigma_m = 0;
  Scalar rms_residual_m = 0;             // RMS of rho_i - |p - a_i| - b
  int iterations = 0;
  int downweighted = 0;                  // robust: arrivals with Huber weight < 1 at the solution
};

// Status codes: kInvalidArgument (null arrays, non-finite arrival or anchor, sigma <= 0, bad options),
// kDegenerate (too few anchors: 3D needs >= 5 not coplanar or >= 5 coplanar with a height range on
// one side, 2D >= 4 not collinear; >= D + 1 with an initial guess; collinear / coplanar anchors;
// ill-conditioned at the solution), kNotConverged (iteration limit).
Result<TdoaSolution> SolveTdoa(const TdoaInput& input, const TdoaOptions& options);

// DOP of a TDoA fix at `position` with the given anchors (unit sigma, emission time marginalised).
Result<DilutionOfPrecision> ComputeTdoaDop(const Vector3* anchor_positions, size_t count, const Vector3& position,
                                           bool fixed_height_mode);

}  // namespace uwb
