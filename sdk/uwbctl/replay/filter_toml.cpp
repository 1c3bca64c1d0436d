#include "sdk/uwbctl/replay/filter_toml.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

namespace uwb {
namespace {

enum class KeyType { kReal, kBool, kMode, kReplayBool };

struct KeyDescriptor {
  const char* name;
  KeyType type;
  Scalar FilterSettings::*real = nullptr;
  bool FilterSettings::*flag = nullptr;
  bool ReplayFilterConfig::*replay_flag = nullptr;
};

constexpr KeyDescriptor Real(const char* n, Scalar FilterSettings::*m) { return {n, KeyType::kReal, m, nullptr, nullptr}; }

// Every FilterSettings field, by its name. Keep in sync with core/estimation/filter_settings.h (and the
// example in docs/formats.md); FilterTomlTest.AcceptsEveryKey lists them too.
const KeyDescriptor kKeys[] = {
    {"mode", KeyType::kMode, nullptr, nullptr, nullptr},
    Real("fixed_height_m", &FilterSettings::fixed_height_m),
    Real("accel_noise_mps2", &FilterSettings::accel_noise_mps2),
    Real("range_sigma_m", &FilterSettings::range_sigma_m),
    Real("gate_sigma", &FilterSettings::gate_sigma),
    Real("gate_recovery_s", &FilterSettings::gate_recovery_s),
    Real("nlos_inflate_db", &FilterSettings::nlos_inflate_db),
    Real("nlos_reject_db", &FilterSettings::nlos_reject_db),
    Real("nlos_max_inflation", &FilterSettings::nlos_max_inflation),
    {"use_anchor_bias", KeyType::kBool, nullptr, &FilterSettings::use_anchor_bias, nullptr},
    Real("min_range_m", &FilterSettings::min_range_m),
    Real("max_range_m", &FilterSettings::max_range_m),
    Real("init_window_s", &FilterSettings::init_window_s),
    Real("init_max_rms_m", &FilterSettings::init_max_rms_m),
    Real("reacquire_sigma_m", &FilterSettings::reacquire_sigma_m),
    Real("init_velocity_sigma_mps", &FilterSettings::init_velocity_sigma_mps),
    Real("coast_velocity_decay_s", &FilterSettings::coast_velocity_decay_s),
    Real("coast_flag_s", &FilterSettings::coast_flag_s),
    Real("track_timeout_s", &FilterSettings::track_timeout_s),
    Real("huber_k_long", &FilterSettings::huber_k_long),
    Real("huber_k_short", &FilterSettings::huber_k_short),
    Real("bias_learn_s", &FilterSettings::bias_learn_s),
    Real("bias_prior_s", &FilterSettings::bias_prior_s),
    Real("bias_min_m", &FilterSettings::bias_min_m),
    Real("bias_max_m", &FilterSettings::bias_max_m),
    Real("noise_adapt_s", &FilterSettings::noise_adapt_s),
    Real("noise_max_scale", &FilterSettings::noise_max_scale),
    Real("correlation_time_s", &FilterSettings::correlation_time_s),
    Real("still_time_s", &FilterSettings::still_time_s),
    Real("still_exit_nis", &FilterSettings::still_exit_nis),
    Real("still_accel_noise_mps2", &FilterSettings::still_accel_noise_mps2),
    Real("unobserved_velocity_decay_s", &FilterSettings::unobserved_velocity_decay_s),
    Real("hold_diffusion_m2ps", &FilterSettings::hold_diffusion_m2ps),
    Real("lost_diffusion_m2ps", &FilterSettings::lost_diffusion_m2ps),
    Real("lost_max_sigma_m", &FilterSettings::lost_max_sigma_m),
    Real("bounds_margin_m", &FilterSettings::bounds_margin_m),
    {"power_bias_correction", KeyType::kReplayBool, nullptr, nullptr, &ReplayFilterConfig::power_bias_correction},
};

std::string Where(const std::string& name, const toml::source_region& src) {
  return name + ":" + std::to_string(src.begin.line) + ": ";
}

const char* TypeName(const toml::node& v) {
  switch (v.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    default: return "a date/time";
  }
}

bool Apply(const toml::table& table, const std::string& name, ReplayFilterConfig* config, std::string* error) {
  ReplayFilterConfig c = *config;
  for (auto&& [key, value] : table) {
    const KeyDescriptor* d = nullptr;
    for (const KeyDescriptor& k : kKeys) {
      if (key.str() == k.name) d = &k;
    }
    if (d == nullptr) {
      *error = Where(name, key.source()) + "unknown key '" + std::string(key.str()) + "'";
      return false;
    }
    const std::string prefix = Where(name, key.source()) + std::string(key.str()) + ": ";
    switch (d->type) {
      case KeyType::kReal: {
        double v = 0;
        if (const auto* f = value.as_floating_point()) {
          v = f->get();
        } else if (const auto* i = value.as_integer()) {
          v = static_cast<double>(i->get());
        } else {
          *error = prefix + "expected a number, got " + TypeName(value);
          return false;
        }
        if (!std::isfinite(v)) {
          *error = prefix + "must be finite";
          return false;
        }
        c.settings.*(d->real) = Scalar(v);
        break;
      }
      case KeyType::kBool:
      case KeyType::kReplayBool: {
        const auto* b = value.as_boolean();
        if (b == nullptr) {
          *error = prefix + "expected true or false, got " + TypeName(value);
          return false;
        }
        if (d->type == KeyType::kBool) {
          c.settings.*(d->flag) = b->get();
        } else {
          c.*(d->replay_flag) = b->get();
        }
        break;
      }
      case KeyType::kMode: {
        const auto* s = value.as_string();
        if (s == nullptr) {
          *error = prefix + "expected \"3d\" or \"fixed-height\", got " + TypeName(value);
          return false;
        }
        if (s->get() == "3d") {
          c.settings.mode = FilterMode::k3D;
        } else if (s->get() == "fixed-height") {
          c.settings.mode = FilterMode::kFixedHeight;
        } else {
          *error = prefix + "expected \"3d\" or \"fixed-height\", got '" + s->get() + "'";
          return false;
        }
        break;
      }
    }
  }
  const Status st = c.settings.Validate();
  if (!st.ok()) {
    *error = name + ": invalid filter settings: " + st.message();
    return false;
  }
  *config = c;
  return true;
}

}  // namespace

bool ParseFilterToml(std::string_view text, const std::string& name, ReplayFilterConfig* config,
                     std::string* error) {
  try {
    const toml::table table = toml::parse(text, std::string_view(name));
    return Apply(table, name, config, error);
  } catch (const toml::parse_error& e) {
    *error = Where(name, e.source()) + std::string(e.description());
    return false;
  }
}

bool LoadFilterToml(const std::string& path, ReplayFilterConfig* config, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open filter file";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseFilterToml(ss.str(), path, config, error);
}

}  // namespace uwb
