#include "core/estimation/filter_settings.h"

#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(FilterSettings, DefaultsAreValid) { EXPECT_TRUE(FilterSettings{}.Validate().ok()); }

TEST(FilterSettings, EachInvalidFieldIsNamed) {
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  struct Case {
    const char* field;
    std::function<void(FilterSettings&)> spoil;
  };
  const std::vector<Case> cases = {
      {"mode", [](FilterSettings& s) { s.mode = static_cast<FilterMode>(7); }},
      {"fixed_height_m", [&](FilterSettings& s) { s.fixed_height_m = nan; }},
      {"accel_noise_mps2", [](FilterSettings& s) { s.accel_noise_mps2 = 0; }},
      {"range_sigma_m", [](FilterSettings& s) { s.range_sigma_m = -1; }},
      {"gate_sigma", [](FilterSettings& s) { s.gate_sigma = Scalar(0.5); }},
      {"gate_recovery_s", [](FilterSettings& s) { s.gate_recovery_s = 0; }},
      {"nlos_inflate_db", [&](FilterSettings& s) { s.nlos_inflate_db = nan; }},
      {"nlos_reject_db", [](FilterSettings& s) { s.nlos_reject_db = 3; }},
      {"nlos_max_inflation", [](FilterSettings& s) { s.nlos_max_inflation = Scalar(0.9); }},
      {"min_range_m", [&](FilterSettings& s) { s.min_range_m = nan; }},
      {"max_range_m", [](FilterSettings& s) { s.max_range_m = -2; }},
      {"init_window_s", [](FilterSettings& s) { s.init_window_s = 0; }},
      {"init_max_rms_m", [&](FilterSettings& s) { s.init_max_rms_m = nan; }},
      {"reacquire_sigma_m", [](FilterSettings& s) { s.reacquire_sigma_m = 0; }},
      {"init_velocity_sigma_mps", [](FilterSettings& s) { s.init_velocity_sigma_mps = 0; }},
      {"coast_velocity_decay_s", [](FilterSettings& s) { s.coast_velocity_decay_s = -1; }},
      {"coast_flag_s", [&](FilterSettings& s) { s.coast_flag_s = nan; }},
      {"track_timeout_s", [](FilterSettings& s) { s.track_timeout_s = 0; }},
      {"huber_k_long", [](FilterSettings& s) { s.huber_k_long = Scalar(0.2); }},
      {"huber_k_short", [&](FilterSettings& s) { s.huber_k_short = nan; }},
      {"bias_learn_s", [](FilterSettings& s) { s.bias_learn_s = -1; }},
      {"bias_prior_s", [](FilterSettings& s) { s.bias_prior_s = s.bias_learn_s; }},
      {"bias_min_m", [](FilterSettings& s) { s.bias_min_m = Scalar(0.1); }},
      {"bias_max_m", [](FilterSettings& s) { s.bias_max_m = Scalar(-0.1); }},
      {"noise_adapt_s", [&](FilterSettings& s) { s.noise_adapt_s = nan; }},
      {"noise_max_scale", [](FilterSettings& s) { s.noise_max_scale = Scalar(0.5); }},
      {"correlation_time_s", [](FilterSettings& s) { s.correlation_time_s = -1; }},
      {"still_time_s", [](FilterSettings& s) { s.still_time_s = 0; }},
      {"still_exit_nis", [](FilterSettings& s) { s.still_exit_nis = Scalar(0.5); }},
      {"still_accel_noise_mps2", [](FilterSettings& s) { s.still_accel_noise_mps2 = 0; }},
      {"unobserved_velocity_decay_s", [](FilterSettings& s) { s.unobserved_velocity_decay_s = 0; }},
      {"hold_diffusion_m2ps", [](FilterSettings& s) { s.hold_diffusion_m2ps = -1; }},
      {"lost_diffusion_m2ps", [&](FilterSettings& s) { s.lost_diffusion_m2ps = nan; }},
      {"lost_max_sigma_m", [](FilterSettings& s) { s.lost_max_sigma_m = 0; }},
      {"bounds_margin_m", [](FilterSettings& s) { s.bounds_margin_m = -1; }},
  };
  for (const Case& c : cases) {
    FilterSettings s;
    c.spoil(s);
    const Status st = s.Validate();
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << c.field;
    EXPECT_NE(std::strstr(st.message(), (std::string("FilterSettings.") + c.field + " ").c_str()), nullptr)
        << c.field << ": " << st.message();
  }
}

TEST(FilterSettings, BoundaryValuesAccepted) {
  FilterSettings s;
  s.nlos_reject_db = s.nlos_inflate_db;  // no inflation band
  s.nlos_max_inflation = 1;
  s.coast_velocity_decay_s = 0;          // decay disabled
  s.coast_flag_s = 0;
  s.gate_sigma = 1;
  EXPECT_TRUE(s.Validate().ok()) << s.Validate().message();
}

}  // namespace
}  // namespace uwb
