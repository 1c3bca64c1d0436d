#include "core/estimation/filter_settings.h"

#include <cmath>

namespace uwb {
namespace {

bool PositiveFinite(Scalar v) { return std::isfinite(v) && v > 0; }
bool NonNegativeFinite(Scalar v) { return std::isfinite(v) && v >= 0; }

Status Invalid(const char* message) { return Status(StatusCode::kInvalidArgument, message); }

}  // namespace

Status FilterSettings::Validate() const {
  if (mode != FilterMode::k3D && mode != FilterMode::kFixedHeight) {
    return Invalid("FilterSettings.mode must be k3D or kFixedHeight");
  }
  if (!std::isfinite(fixed_height_m)) return Invalid("FilterSettings.fixed_height_m must be finite");
  if (!PositiveFinite(accel_noise_mps2)) {
    return Invalid("FilterSettings.accel_noise_mps2 must be finite and > 0");
  }
  if (!PositiveFinite(range_sigma_m)) return Invalid("FilterSettings.range_sigma_m must be finite and > 0");
  if (!std::isfinite(gate_sigma) || gate_sigma < 1) {
    return Invalid("FilterSettings.gate_sigma must be finite and >= 1");
  }
  if (!PositiveFinite(gate_recovery_s)) {
    return Invalid("FilterSettings.gate_recovery_s must be finite and > 0");
  }
  if (!std::isfinite(nlos_inflate_db)) return Invalid("FilterSettings.nlos_inflate_db must be finite");
  if (!std::isfinite(nlos_reject_db) || nlos_reject_db < nlos_inflate_db) {
    return Invalid("FilterSettings.nlos_reject_db must be finite and >= nlos_inflate_db");
  }
  if (!std::isfinite(nlos_max_inflation) || nlos_max_inflation < 1) {
    return Invalid("FilterSettings.nlos_max_inflation must be finite and >= 1");
  }
  if (!std::isfinite(min_range_m)) return Invalid("FilterSettings.min_range_m must be finite");
  if (!PositiveFinite(max_range_m) || max_range_m <= min_range_m) {
    return Invalid("FilterSettings.max_range_m must be finite, > 0 and > min_range_m");
  }
  if (!PositiveFinite(init_window_s)) return Invalid("FilterSettings.init_window_s must be finite and > 0");
  if (!PositiveFinite(init_max_rms_m)) {
    return Invalid("FilterSettings.init_max_rms_m must be finite and > 0");
  }
  if (!PositiveFinite(reacquire_sigma_m)) {
    return Invalid("FilterSettings.reacquire_sigma_m must be finite and > 0");
  }
  if (!PositiveFinite(init_velocity_sigma_mps)) {
    return Invalid("FilterSettings.init_velocity_sigma_mps must be finite and > 0");
  }
  if (!NonNegativeFinite(coast_velocity_decay_s)) {
    return Invalid("FilterSettings.coast_velocity_decay_s must be finite and >= 0");
  }
  if (!NonNegativeFinite(coast_flag_s)) return Invalid("FilterSettings.coast_flag_s must be finite and >= 0");
  if (!PositiveFinite(track_timeout_s)) {
    return Invalid("FilterSettings.track_timeout_s must be finite and > 0");
  }
  if (!std::isfinite(huber_k_long) || huber_k_long < Scalar(0.5)) {
    return Invalid("FilterSettings.huber_k_long must be finite and >= 0.5");
  }
  if (!std::isfinite(huber_k_short) || huber_k_short < Scalar(0.5)) {
    return Invalid("FilterSettings.huber_k_short must be finite and >= 0.5");
  }
  if (!NonNegativeFinite(bias_learn_s)) return Invalid("FilterSettings.bias_learn_s must be finite and >= 0");
  if (!std::isfinite(bias_prior_s) || bias_prior_s <= bias_learn_s) {
    return Invalid("FilterSettings.bias_prior_s must be finite and > bias_learn_s");
  }
  if (!std::isfinite(bias_min_m) || bias_min_m > 0) return Invalid("FilterSettings.bias_min_m must be finite and <= 0");
  if (!std::isfinite(bias_max_m) || bias_max_m < 0) return Invalid("FilterSettings.bias_max_m must be finite and >= 0");
  if (!NonNegativeFinite(noise_adapt_s)) return Invalid("FilterSettings.noise_adapt_s must be finite and >= 0");
  if (!std::isfinite(noise_max_scale) || noise_max_scale < 1) {
    return Invalid("FilterSettings.noise_max_scale must be finite and >= 1");
  }
  if (!NonNegativeFinite(correlation_time_s)) {
    return Invalid("FilterSettings.correlation_time_s must be finite and >= 0");
  }
  if (!PositiveFinite(still_time_s)) return Invalid("FilterSettings.still_time_s must be finite and > 0");
  if (!std::isfinite(still_exit_nis) || still_exit_nis < 1) {
    return Invalid("FilterSettings.still_exit_nis must be finite and >= 1");
  }
  if (!PositiveFinite(still_accel_noise_mps2)) {
    return Invalid("FilterSettings.still_accel_noise_mps2 must be finite and > 0");
  }
  if (!PositiveFinite(unobserved_velocity_decay_s)) {
    return Invalid("FilterSettings.unobserved_velocity_decay_s must be finite and > 0");
  }
  if (!NonNegativeFinite(hold_diffusion_m2ps)) {
    return Invalid("FilterSettings.hold_diffusion_m2ps must be finite and >= 0");
  }
  if (!NonNegativeFinite(lost_diffusion_m2ps)) {
    return Invalid("FilterSettings.lost_diffusion_m2ps must be finite and >= 0");
  }
  if (!PositiveFinite(lost_max_sigma_m)) return Invalid("FilterSettings.lost_max_sigma_m must be finite and > 0");
  if (!NonNegativeFinite(bounds_margin_m)) return Invalid("FilterSettings.bounds_margin_m must be finite and >= 0");
  return Status::Ok();
}

}  // namespace uwb
