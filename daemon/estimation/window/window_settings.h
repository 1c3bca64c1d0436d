// WindowSettings: the tunables of the gateway's sliding-window estimator (window_estimator.h) that
// FilterSettings (core/estimation/filter_settings.h) does not already carry. FilterSettings still
// sets the mode, height, motion noise, LOS range sigma, NLOS power thresholds, plausibility limits,
// acquisition and time-outs; the defaults below need no tuning per site (no config surface).
// Plain value; thread-safe to copy.
#pragma once

#include "core/common/status.h"

namespace uwb {

struct WindowSettings {
  // Length of the window, seconds: states older than this behind the head are marginalised into the
  // prior. The ring buffers may shorten it at high range rates (kMaxWindowRanges).
  double window_s = 2.0;
  // One state ("node") per this interval, seconds; ranges in between refer to the node before them
  // through the constant-velocity model.
  double node_spacing_s = 0.1;
  // Gauss-Newton iterations (relinearised, with step halving) per full window solve.
  int max_iterations = 4;
  // Robust loss of z = (measured - predicted) / adapted sigma: quadratic up to |z| = *_quadratic,
  // Cauchy-like beyond with scale *_scale (window_estimator.cpp, SkewedLoss). Residuals measured
  // LONGER than predicted (NLOS-like) leave the quadratic part sooner and lose weight faster than
  // SHORTER ones (only module glitches read short): a physical path is never shorter than the
  // direct one.
  double long_quadratic = 3.0;
  double long_scale = 3.0;
  double short_quadratic = 4.0;
  double short_scale = 5.0;
  // A range whose robust weight ends below this counts as rejected (kRejectedGate); below 0.5 as
  // down-weighted.
  double reject_weight = 0.1;
  // The measurement sigma adapts to the prediction residuals within [min_sigma_m,
  // max_sigma_factor x FilterSettings::range_sigma_m], averaged over about this many ranges. The
  // floor is the EKF's default range sigma: uncalibrated per-anchor biases make range errors
  // correlated over time, and the white-noise spread the residuals show understates them (a floor
  // of 0.02 m made the smoother follow the noise and lose to the EKF on paper-room).
  double min_sigma_m = 0.1;
  double max_sigma_factor = 5.0;
  double sigma_memory_ranges = 200;
  // Under-determined (fewer than D anchors heard within `sparse_window_s`): a tag whose heard
  // ranges change by less than `still_speed_mps` is held (velocity prior sigma
  // `still_velocity_sigma_mps`), otherwise its velocity decays (FilterSettings::coast_velocity_decay_s).
  double sparse_window_s = 1.0;
  double still_speed_mps = 0.1;
  double still_velocity_sigma_mps = 0.02;
  // Moving and under-determined: also a velocity prior towards zero of this sigma on each node
  // (0: none); without it a forklift heard by one anchor runs off along the range circle.
  double damp_velocity_sigma_mps = 0.3;
  // Site bounds: a state outside them is pulled back with this sigma, metres; fixes outside them
  // (by more than bounds_margin_m) are refused.
  double bounds_sigma_m = 0.05;
  double bounds_margin_m = 0.3;

  // kInvalidArgument naming the field for a value out of range.
  Status Validate() const;
};

}  // namespace uwb
