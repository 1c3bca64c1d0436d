#include "daemon/estimation/window/window_settings.h"

#include <cmath>

namespace uwb {
namespace {

bool Positive(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

Status WindowSettings::Validate() const {
  if (!Positive(node_spacing_s) || node_spacing_s > 1.0) {
    return Status(StatusCode::kInvalidArgument, "window: node_spacing_s must be in (0, 1] s");
  }
  if (!Positive(window_s) || window_s < 2 * node_spacing_s || window_s > 30.0) {
    return Status(StatusCode::kInvalidArgument, "window: window_s must be in [2 node_spacing_s, 30] s");
  }
  if (max_iterations < 1 || max_iterations > 50) {
    return Status(StatusCode::kInvalidArgument, "window: max_iterations must be in [1, 50]");
  }
  if (!Positive(long_scale) || !Positive(short_scale) || !Positive(long_quadratic) || !Positive(short_quadratic)) {
    return Status(StatusCode::kInvalidArgument, "window: long_/short_ quadratic and scale must be > 0");
  }
  if (!(reject_weight > 0 && reject_weight < 0.5)) {
    return Status(StatusCode::kInvalidArgument, "window: reject_weight must be in (0, 0.5)");
  }
  if (!Positive(min_sigma_m) || !(max_sigma_factor >= 1) || !std::isfinite(max_sigma_factor) ||
      !(sigma_memory_ranges >= 1) || !std::isfinite(sigma_memory_ranges)) {
    return Status(StatusCode::kInvalidArgument,
                  "window: min_sigma_m > 0, max_sigma_factor >= 1 and sigma_memory_ranges >= 1 required");
  }
  if (!Positive(sparse_window_s) || !Positive(still_speed_mps) || !Positive(still_velocity_sigma_mps) ||
      !(damp_velocity_sigma_mps >= 0) || !std::isfinite(damp_velocity_sigma_mps) || !Positive(bounds_sigma_m) || !(bounds_margin_m >= 0) ||
      !std::isfinite(bounds_margin_m)) {
    return Status(StatusCode::kInvalidArgument,
                  "window: sparse_window_s, still_*, bounds_sigma_m must be > 0, "
                  "bounds_margin_m >= 0");
  }
  return Status();
}

}  // namespace uwb
