#include "sdk/uwbctl/replay/filter_toml.h"

#include <gtest/gtest.h>

#include <string>

namespace uwb {
namespace {

TEST(FilterTomlTest, EmptyFileKeepsDefaults) {
  ReplayFilterConfig c;
  std::string error;
  ASSERT_TRUE(ParseFilterToml("", "f.toml", &c, &error)) << error;
  const FilterSettings d;
  EXPECT_EQ(c.settings.mode, d.mode);
  EXPECT_EQ(c.settings.gate_sigma, d.gate_sigma);
  EXPECT_FALSE(c.power_bias_correction);
}

TEST(FilterTomlTest, SetsEveryKind) {
  ReplayFilterConfig c;
  std::string error;
  const char* text =
      "# comment\n"
      "mode = \"fixed-height\"\n"
      "fixed_height_m = 1.25\n"
      "accel_noise_mps2 = 2\n"  // integer for a real key
      "gate_sigma = 4.5\n"
      "use_anchor_bias = false\n"
      "power_bias_correction = true\n";
  ASSERT_TRUE(ParseFilterToml(text, "f.toml", &c, &error)) << error;
  EXPECT_EQ(c.settings.mode, FilterMode::kFixedHeight);
  EXPECT_NEAR(double(c.settings.fixed_height_m), 1.25, 1e-6);
  EXPECT_NEAR(double(c.settings.accel_noise_mps2), 2.0, 1e-6);
  EXPECT_NEAR(double(c.settings.gate_sigma), 4.5, 1e-6);
  EXPECT_FALSE(c.settings.use_anchor_bias);
  EXPECT_TRUE(c.power_bias_correction);
}

TEST(FilterTomlTest, AcceptsEveryKey) {
  const FilterSettings d;
  const char* text =
      "mode = \"3d\"\nfixed_height_m = 1.0\naccel_noise_mps2 = 1.5\nrange_sigma_m = 0.1\n"
      "gate_sigma = 3.5\ngate_recovery_s = 1.0\nnlos_inflate_db = 6.0\nnlos_reject_db = 12.0\n"
      "nlos_max_inflation = 4.0\nuse_anchor_bias = true\nmin_range_m = -0.5\nmax_range_m = 200.0\n"
      "init_window_s = 0.5\ninit_max_rms_m = 0.5\nreacquire_sigma_m = 0.3\ninit_velocity_sigma_mps = 1.0\n"
      "coast_velocity_decay_s = 2.0\ncoast_flag_s = 0.5\ntrack_timeout_s = 3.0\npower_bias_correction = false\n"
      "huber_k_long = 1.5\nhuber_k_short = 2.5\nbias_learn_s = 12.0\nbias_prior_s = 120.0\nbias_min_m = -0.3\n"
      "bias_max_m = 1.5\nnoise_adapt_s = 5.0\nnoise_max_scale = 4.0\ncorrelation_time_s = 0.05\nstill_time_s = 1.0\n"
      "still_exit_nis = 4.0\nstill_accel_noise_mps2 = 0.05\nunobserved_velocity_decay_s = 0.5\n"
      "hold_diffusion_m2ps = 0.01\nlost_diffusion_m2ps = 0.05\nlost_max_sigma_m = 3.0\nbounds_margin_m = 0.3\n";
  ReplayFilterConfig c;
  std::string error;
  ASSERT_TRUE(ParseFilterToml(text, "f.toml", &c, &error)) << error;
  EXPECT_NEAR(double(c.settings.reacquire_sigma_m), 0.3, 1e-6);
  EXPECT_NEAR(double(c.settings.track_timeout_s), 3.0, 1e-6);
  EXPECT_NEAR(double(c.settings.fixed_height_m), 1.0, 1e-6);
  EXPECT_NE(c.settings.fixed_height_m, d.fixed_height_m);
  EXPECT_NEAR(double(c.settings.bias_learn_s), 12.0, 1e-6);
  EXPECT_NE(c.settings.bias_learn_s, d.bias_learn_s);
}

TEST(FilterTomlTest, ErrorsCarryFileAndLine) {
  struct Case {
    const char* text;
    const char* message;
  };
  const Case cases[] = {
      {"gate_sigma = 3\nbogus_key = 1\n", "f.toml:2: unknown key 'bogus_key'"},
      {"\n\ngate_sigma = \"wide\"\n", "f.toml:3: gate_sigma: expected a number, got a string"},
      {"use_anchor_bias = 1\n", "f.toml:1: use_anchor_bias: expected true or false, got an integer"},
      {"mode = \"2d\"\n", "f.toml:1: mode: expected \"3d\" or \"fixed-height\", got '2d'"},
      {"[filter]\ngate_sigma = 3\n", "f.toml:1: unknown key 'filter'"},
      {"range_sigma_m = nan\n", "f.toml:1: range_sigma_m: must be finite"},
  };
  for (const Case& k : cases) {
    ReplayFilterConfig c;
    std::string error;
    EXPECT_FALSE(ParseFilterToml(k.text, "f.toml", &c, &error)) << k.text;
    EXPECT_EQ(error, k.message);
  }
}

TEST(FilterTomlTest, SyntaxErrorHasLine) {
  ReplayFilterConfig c;
  std::string error;
  EXPECT_FALSE(ParseFilterToml("gate_sigma = 3\ngate_sigma 4\n", "f.toml", &c, &error));
  EXPECT_EQ(error.rfind("f.toml:2: ", 0), 0u) << error;
}

TEST(FilterTomlTest, ValidateIsApplied) {
  ReplayFilterConfig c;
  std::string error;
  EXPECT_FALSE(ParseFilterToml("range_sigma_m = -1\n", "f.toml", &c, &error));
  EXPECT_EQ(error.rfind("f.toml: invalid filter settings: ", 0), 0u) << error;
  EXPECT_EQ(c.settings.range_sigma_m, FilterSettings().range_sigma_m);  // unchanged on failure
}

TEST(FilterTomlTest, MissingFile) {
  ReplayFilterConfig c;
  std::string error;
  EXPECT_FALSE(LoadFilterToml("/nonexistent/f.toml", &c, &error));
  EXPECT_EQ(error, "/nonexistent/f.toml: cannot open filter file");
}

}  // namespace
}  // namespace uwb
