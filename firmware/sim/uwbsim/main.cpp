// uwbsim: a simulated UWB site running the tag and anchor firmware. See docs/operations.md.
//   uwbsim --scenario FILE --gateway HOST:PORT --gateway-key FILE [--preconfigured] [--calibrated]
//   uwbsim --scenario FILE --offline --duration SECONDS --out DIR [--calibrated]
//   uwbsim --scenario FILE --write-survey FILE.csv [--calibrated]
// Real time also takes [--console-pty] (every board's provisioning console on a pseudo-terminal,
// its path printed) and [--factory-new ID]... (those boards start unprovisioned: no gateway, no
// keys, no config; provision them over their console with `uwbctl provision --serial PATH`).
// Every mode takes [--seed N] (replaces the scenario's [sim] seed), [--no-diagnostics] (radios
// report no rx/fp power; ranges.csv gets empty power columns) and [--radio sim|dw3000] (dw3000:
// every board runs the real DW3000 driver over the register-level model instead of SimRadio).
// Firmware updates (issue 14; docs/simulator.md): [--release-key FILE]... (trusted release public
// keys, hex), [--hardware-revision N], [--flash-slot-kib N], [--ota-health-check-s S].
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "firmware/sim/scenario.h"
#include "firmware/sim/uwbsim/offline_run.h"
#include "firmware/sim/uwbsim/realtime_run.h"
#include "firmware/sim/uwbsim/sim_site.h"

namespace {

using namespace uwb::sim;

bool WriteSurvey(const Scenario& scenario, bool calibrated, const std::string& path, std::string* error) {
  World world(scenario);
  std::ofstream out(path);
  if (!out) {
    *error = path + ": cannot write";
    return false;
  }
  out << "id,x,y,z,antenna_delay,device\n";
  for (size_t i = 0; i < world.board_count(); ++i) {
    Board& b = world.board(i);
    if (b.role != BoardRole::kAnchor) continue;
    char line[160];
    std::snprintf(line, sizeof line, "%s,%.4f,%.4f,%.4f,%u,0x%016llx\n", HexId(b.id()).c_str(),
                  b.configured_position.x(), b.configured_position.y(), b.configured_position.z(),
                  unsigned(ConfiguredAnchorDelay(b, calibrated)),
                  static_cast<unsigned long long>(kDeviceIdBase | b.id()));
    out << line;
  }
  if (!out) {
    *error = path + ": write failed";
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"uwbsim: simulated UWB site running the tag and anchor firmware"};
  std::string scenario_path, gateway, gateway_key, out_dir, survey_path;
  bool offline = false, preconfigured = false, calibrated = false, quiet = false;
  double duration = 0;
  ScenarioOverrides overrides;
  uint64_t seed = 0;
  app.add_option("--scenario", scenario_path, "scenario TOML file")->required();
  app.add_flag("--offline", offline, "run as fast as possible, no gateway, write --out files");
  app.add_option("--duration", duration, "simulated seconds (offline: required; real time: 0 = until Ctrl-C)");
  app.add_option("--out", out_dir, "offline output directory");
  app.add_option("--gateway", gateway, "gateway HOST:PORT (IPv4, [IPv6] or name)");
  app.add_option("--gateway-key", gateway_key, "gateway public key file (hex, <state-dir>/gateway.pub)");
  app.add_flag("--preconfigured", preconfigured, "real time: boards start with the scenario config");
  app.add_flag("--calibrated", calibrated, "boards know their true antenna delays");
  app.add_option("--write-survey", survey_path, "write the anchors as a survey CSV for uwbd --survey");
  app.add_flag("--quiet", quiet, "no progress on stderr");
  bool console_pty = false;
  std::vector<uint32_t> factory_new;
  app.add_flag("--console-pty", console_pty, "real time: every board's serial console on a pseudo-terminal");
  app.add_option("--factory-new", factory_new, "real time: scenario board ids that start unprovisioned (repeatable)");
  CLI::Option* seed_option =
      app.add_option("--seed", seed, "replace the scenario's [sim] seed (every random draw follows it)");
  app.add_flag("--no-diagnostics", overrides.no_diagnostics,
               "radios report no rx/fp power (as [sim] diagnostics = false)");
  std::string radio = "sim";
  app.add_option("--radio", radio, "sim: direct simulated radio; dw3000: DW3000 driver + register model")
      ->check(CLI::IsMember({"sim", "dw3000"}));
  std::vector<std::string> release_key_files;
  app.add_option("--release-key", release_key_files,
                 "trusted firmware release public key file (64 hex digits; up to 2; none: every OTA offer is refused)");
  unsigned hardware_revision = 1;
  app.add_option("--hardware-revision", hardware_revision, "every board's hardware revision (Hello, OTA image check)")
      ->check(CLI::Range(0u, 65535u));
  size_t flash_slot_kib = 0;
  app.add_option("--flash-slot-kib", flash_slot_kib,
                 "size of each of a board's two firmware image slots in KiB (default 64; a 1 MiB image needs >= 1025)")
      ->check(CLI::Range(size_t{1}, size_t{16 * 1024 + 1}));
  double health_check_s = 30;
  app.add_option("--ota-health-check-s", health_check_s,
                 "seconds a trial image has to pass its health check before it is rolled back")
      ->check(CLI::Range(1.0, 3600.0));
  CLI11_PARSE(app, argc, argv);
  SiteOptions ota_site;
  if (release_key_files.size() > uwb::kMaxReleaseKeys) {
    std::fprintf(stderr, "uwbsim: --release-key: at most %zu keys\n", uwb::kMaxReleaseKeys);
    return 2;
  }
  for (const std::string& f : release_key_files) {
    uwb::PublicKey k{};
    std::string key_error;
    if (!LoadPublicKeyHex(f, &k, &key_error)) {
      std::fprintf(stderr, "uwbsim: --release-key: %s\n", key_error.c_str());
      return 2;
    }
    ota_site.release_keys.push_back(k);
  }
  ota_site.hardware_revision = static_cast<uint16_t>(hardware_revision);
  ota_site.flash_slot_bytes = flash_slot_kib * 1024;
  ota_site.ota_health_check_ms = static_cast<uint32_t>(health_check_s * 1000);
  auto with_ota = [&ota_site](SiteOptions* o) {
    o->release_keys = ota_site.release_keys;
    o->hardware_revision = ota_site.hardware_revision;
    o->flash_slot_bytes = ota_site.flash_slot_bytes;
    o->ota_health_check_ms = ota_site.ota_health_check_ms;
  };
  const SiteRadio site_radio = radio == "dw3000" ? SiteRadio::kDw3000 : SiteRadio::kSim;
  if (seed_option->count() > 0) overrides.seed = seed;

  ScenarioOrError loaded = LoadScenario(scenario_path);
  if (!loaded.ok()) {
    std::fprintf(stderr, "uwbsim: %s\n", loaded.error().ToString().c_str());
    return 2;
  }
  ApplyOverrides(overrides, loaded.scenario());
  const Scenario& scenario = loaded.scenario();
  std::string error;
  if (!survey_path.empty()) {
    if (!WriteSurvey(scenario, calibrated, survey_path, &error)) {
      std::fprintf(stderr, "uwbsim: %s\n", error.c_str());
      return 1;
    }
    if (!offline && gateway.empty()) return 0;
  }
  if (offline) {
    if (duration <= 0 || out_dir.empty()) {
      std::fprintf(stderr, "uwbsim: --offline needs --duration SECONDS > 0 and --out DIR\n");
      return 2;
    }
    OfflineOptions o;
    o.duration_s = duration;
    o.out_dir = out_dir;
    o.site.preconfigured = true;
    o.site.calibrated_antenna_delays = calibrated;
    o.site.radio = site_radio;
    with_ota(&o.site);
    if (!quiet) {
      o.progress = [](double t, double total) {
        std::fprintf(stderr, "uwbsim: %.1f / %.1f s simulated\n", t, total);
      };
    }
    OfflineSummary s;
    if (!RunOffline(scenario, o, &s, &error)) {
      std::fprintf(stderr, "uwbsim: %s\n", error.c_str());
      return 1;
    }
    if (!quiet) {
      std::fprintf(stderr,
                   "uwbsim: %.1f s in %.2f s wall (%.0fx), %.1f updates/s, round %.2f ms median, "
                   "%llu/%llu rounds lost, %llu collisions\n",
                   s.sim_time_s, s.wall_time_s, s.sim_time_s / std::max(1e-9, s.wall_time_s),
                   s.updates_per_s_total, s.round_time_ms_median,
                   static_cast<unsigned long long>(s.lost_rounds),
                   static_cast<unsigned long long>(s.rounds),
                   static_cast<unsigned long long>(s.collisions));
    }
    return 0;
  }
  if (gateway.empty() || gateway_key.empty()) {
    std::fprintf(stderr, "uwbsim: real-time mode needs --gateway HOST:PORT and --gateway-key FILE "
                         "(or use --offline)\n");
    return 2;
  }
  RealtimeOptions r;
  if (!ParseHostPort(gateway, &r.gateway_host, &r.gateway_port)) {
    std::fprintf(stderr, "uwbsim: --gateway: expected HOST:PORT, got '%s'\n", gateway.c_str());
    return 2;
  }
  if (!LoadPublicKeyHex(gateway_key, &r.site.gateway_public_key, &error)) {
    std::fprintf(stderr, "uwbsim: --gateway-key: %s\n", error.c_str());
    return 2;
  }
  if (!factory_new.empty() && !console_pty) {
    std::fprintf(stderr, "uwbsim: --factory-new boards can only be provisioned over --console-pty\n");
    return 2;
  }
  for (uint32_t id : factory_new) {
    bool found = false;
    for (const auto& a : scenario.anchors) found = found || a.id == id;
    for (const auto& t : scenario.tags) found = found || t.id == id;
    if (!found) {
      std::fprintf(stderr, "uwbsim: --factory-new %u: no board with that id in the scenario\n", id);
      return 2;
    }
  }
  r.duration_s = duration;
  r.console_ptys = console_pty;
  r.site.factory_new = factory_new;
  r.site.preconfigured = preconfigured;
  r.site.calibrated_antenna_delays = calibrated;
  r.site.radio = site_radio;
  with_ota(&r.site);
  r.verbose = !quiet;
  const int rc = RunRealtime(scenario, r, &error);
  if (rc != 0) std::fprintf(stderr, "uwbsim: %s\n", error.c_str());
  return rc;
}
