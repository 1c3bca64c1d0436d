// Runs the built `uwbsim` offline as a subprocess for bench/accuracy_bench, with a seed override.
// Host-only (POSIX). Thread-safety: plain functions.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/common/status.h"

namespace uwb::bench {

struct UwbsimInfo {
  std::string path;
  bool has_seed_option = false;  // `--seed N` in `uwbsim --help`
};

// Runs `path --help`; kNotFound when it cannot be run.
Result<UwbsimInfo> ProbeUwbsim(const std::string& path, const std::string& scratch_dir);

// The scenario TOML with `seed = N` in its [sim] table (replaced, or added; the table is added when
// missing). Other tables' `seed` keys (e.g. a random walk's) are left alone.
std::string ScenarioWithSeed(std::string_view toml, uint64_t seed);

// `uwbsim --scenario S --offline --duration D --out DIR --quiet` with the seed passed as --seed or,
// without that option, through a copy of the scenario in DIR/scenario.toml. uwbsim's output goes to
// DIR/uwbsim.log; a failure returns its last lines.
Status RunUwbsim(const UwbsimInfo& sim, const std::string& scenario_path, uint64_t seed, double duration_s,
                 const std::string& out_dir);

}  // namespace uwb::bench
