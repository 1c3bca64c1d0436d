// Filter settings of `uwbctl replay --filter FILE.toml`.
//
// The file is a flat TOML table whose keys are the FilterSettings field names
// (core/estimation/filter_settings.h), plus replay-only keys:
//   mode = "3d" | "fixed-height"      fixed_height_m = 1.2
//   accel_noise_mps2 = 1.5            use_anchor_bias = true      ... (every FilterSettings field)
//   power_bias_correction = false     (replay only: subtract PowerRangeBiasM(rx_dbm), see below)
// Keys that are not listed, nested tables and values of the wrong type are errors reported as
// "FILE:LINE: reason"; integers are accepted for real-valued keys. Keys that are not in the file keep
// the value already in *config (normally the defaults). After reading, FilterSettings::Validate()
// must pass.
//
// power_bias_correction defaults to false: the correction curve (core/ranging/range_bias.h) is a
// DW1000 characterisation, a board's antenna-delay calibration already absorbs the bias at its
// calibration distance, and many firmwares correct ranges before logging them, so applying it
// unconditionally would add error to logs it does not fit. Turn it on for raw, uncalibrated logs.
//
// Host-only (toml++ with exceptions inside; none escape). Thread-safety: plain functions.
#pragma once

#include <string>
#include <string_view>

#include "core/estimation/filter_settings.h"

namespace uwb {

struct ReplayFilterConfig {
  FilterSettings settings;
  bool power_bias_correction = false;
};

// Reads `path` into *config. On failure returns false and sets *error ("FILE:LINE: reason").
bool LoadFilterToml(const std::string& path, ReplayFilterConfig* config, std::string* error);
// The same for text in memory; `name` stands for the file name in errors.
bool ParseFilterToml(std::string_view text, const std::string& name, ReplayFilterConfig* config,
                     std::string* error);

}  // namespace uwb
