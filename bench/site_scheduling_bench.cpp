// site_scheduling_bench: what a site of many anchors and tags gets from the gateway's scheduling
// (issue 12), measured with the real firmware in the simulator against the real GatewayCore in
// lockstep (tests/support/gateway_cosim.h), on simulated time. Every number is from the simulator.
//
// For each scenario and each mode it prints one block:
//   site      the site-wide TDMA plan (every tag one slot with every anchor; before issue 12)
//   per-tag   per-tag scheduling (anchor sets, spatial reuse, adaptive rates)
// Lines: tags with a fix / all; position updates/s over the site; the moving rate (fixes per second
// in the seconds a tag moved: min, p10, median over tags); 2-D error p50/p95 over fixes with at
// least 4 anchors in line of sight (the first 2 s after a tag's first fix left out); the longest
// time a tag was without a fix after its first (tags never fixed are only in the `fixed` count); collision loss (frames a receiver locked on and lost
// to an overlap, over those plus the frames received); schedule latency (decision to the tag's
// APPLIED ack: p50, p95, max); the scheduler's starved tags; wall time.
// With --check it exits 1 if a number misses the issue's targets for the scenario (warehouse:
// moving rate >= 9.5 Hz for every tag, p95 <= 0.15 m, gap <= 1 s; hall: >= 2500 updates/s, collision
// loss < 1 %; any: schedule latency p95 <= 300 ms).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <spdlog/spdlog.h>

#include "firmware/sim/scenario.h"
#include "firmware/sim/world.h"
#include "tests/support/gateway_cosim.h"

namespace {

using uwb::testing::CosimOptions;
using uwb::testing::CosimTagTrack;
using uwb::testing::GatewayCosim;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[size_t(std::lround(q * double(v.size() - 1)))];
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

// The gateway's site settings for a scenario: its rate; 3D, or fixed height at the first tag's
// height when the anchors are coplanar AND hang lower than 2 m (then the cosim's site bounds give
// no height range below them, so a 3D fix would have a mirror ambiguity); the scheduler's path loss
// exponent is the scenario's (what an installer measures on site). Ceiling anchors (all at one
// height above 2 m, the warehouse and the hall) run 3D: the bounds' height range (floor to 1 m
// below the anchors, tests/support/gateway_cosim.h) puts the tags below them.
// `filter_mode`: "auto" (the rule above), "3d", or "fixed-height" (at the first tag's height).
std::string SettingsFor(const uwb::sim::Scenario& sc, bool per_tag, bool capture, uint32_t max_anchors,
                        const std::string& filter_mode) {
  double zmin = 1e9, zmax = -1e9;
  for (const auto& a : sc.anchors) {
    zmin = std::min(zmin, a.position.z());
    zmax = std::max(zmax, a.position.z());
  }
  std::string filter;
  const bool fixed = filter_mode == "fixed-height" ||
                     (filter_mode == "auto" && zmax - zmin < 1.0 && !uwb::testing::TagHeightRangeOf(sc).ceiling);
  if (fixed && !sc.tags.empty()) {
    uwb::sim::World w(sc);
    const auto p = w.TruthAt(sc.tags[0].id, 0);
    char f[96];
    std::snprintf(f, sizeof f, R"("filter":{"mode":"fixed_height","fixed_height_m":%.2f},)", p ? p->z() : 1.0);
    filter = f;
  }
  char s[320];
  std::snprintf(s, sizeof s, R"({"rate_hz":%.3f,%s"scheduling":{"per_tag":%s,"max_anchors":%u,"capture":%s,"path_loss_exponent":%.2f}})",
                sc.ranging.rate_hz, filter.c_str(), per_tag ? "true" : "false", max_anchors, capture ? "true" : "false",
                sc.channel.path_loss_exponent);
  return s;
}

struct Result {
  size_t tags = 0, fixed = 0;
  double updates_per_s = 0;
  double moving_min = NAN, moving_p10 = NAN, moving_p50 = NAN;
  double p50 = NAN, p95 = NAN;
  size_t error_samples = 0;
  double longest_gap_s = 0;
  uint16_t gap_tag = 0;
  double collision_loss = 0;
  double lat_p50_ms = NAN, lat_p95_ms = NAN, lat_max_ms = NAN;
  double fix_latency_p50_ms = NAN, fix_latency_p95_ms = NAN;
  size_t starved = 0;
  double planned_hz = 0;      // the slot plan's sum of tag rates at the end
  uint32_t planned_slots = 0;  // slots per superframe in that plan
  size_t planned_tags = 0;
  double wall_s = 0, sim_s = 0;
  std::vector<std::string> tag_lines;  // --tags: one line per tag
};

Result Run(const uwb::sim::Scenario& sc, const std::string& settings, double duration_s, double warmup_s,
           bool progress, bool per_tag_lines) {
  const std::string dir = std::filesystem::temp_directory_path() /
                          ("uwb-site-sched-bench-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  Result r;
  const auto wall0 = std::chrono::steady_clock::now();
  {
    CosimOptions o;
    o.state_dir = dir;
    o.site_settings_json = settings;
    GatewayCosim sim(sc, o);
    if (const uwb::Status st = sim.Start(); !st.ok()) {
      std::fprintf(stderr, "site_scheduling_bench: %s: %s\n", sc.name.c_str(), st.ToString().c_str());
      std::exit(2);
    }
    // Per second: did the tag move (truth at the start and end of the second), how many fixes.
    std::map<uint16_t, std::pair<double, double>> moving;  // tag -> (fixes in moving seconds, moving seconds)
    std::vector<size_t> seen(sim.tracks().size(), 0);
    uwb::sim::World& world = sim.site().world();
    for (double t = 1; t <= duration_s + 1e-9; t += 1) {
      std::vector<std::optional<Eigen::Vector3d>> before;
      for (const CosimTagTrack& k : sim.tracks()) before.push_back(world.TruthAt(k.tag, int64_t((t - 1) * 1e12)));
      sim.RunUntil(t);
      for (size_t i = 0; i < sim.tracks().size(); ++i) {
        const CosimTagTrack& k = sim.tracks()[i];
        const size_t fixes = k.fix_t_ns.size() - seen[i];
        seen[i] = k.fix_t_ns.size();
        if (t <= warmup_s || k.fix_t_ns.empty()) continue;
        const auto after = world.TruthAt(k.tag, int64_t(t * 1e12));
        const auto mid = world.TruthAt(k.tag, int64_t((t - 0.5) * 1e12));
        if (!before[i] || !after || !mid) continue;
        if ((*after - *mid).norm() > 0.025 && (*mid - *before[i]).norm() > 0.025) {
          moving[k.tag].first += double(fixes);
          moving[k.tag].second += 1;
        }
      }
      if (progress && std::fmod(t, 10.0) < 1e-9)
        std::fprintf(stderr, "  %s: %.0f / %.0f s simulated (%.0f s wall)\n", sc.name.c_str(), t, duration_s,
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
    }
    r.sim_s = duration_s;
    std::vector<double> errors, rates, fix_latency_ms;
    size_t fixes_measured = 0;
    for (const CosimTagTrack& k : sim.tracks()) {
      ++r.tags;
      if (k.fix_t_ns.empty()) continue;  // never fixed: counted in `tags fixed`, not as a gap
      ++r.fixed;
      const int64_t first = k.fix_t_ns.front();
      std::vector<double> tag_errors;
      double tag_gap = 0;
      for (size_t i = 0; i < k.fix_t_ns.size(); ++i) {
        const double ts = double(k.fix_t_ns[i]) * 1e-9;
        if (ts > warmup_s) {
          ++fixes_measured;
          fix_latency_ms.push_back(double(k.fix_latency_ns[i]) * 1e-6);
        }
        if (i > 0) {
          const double gap = double(k.fix_t_ns[i] - k.fix_t_ns[i - 1]) * 1e-9;
          tag_gap = std::max(tag_gap, gap);
          if (gap > r.longest_gap_s) {
            r.longest_gap_s = gap;
            r.gap_tag = k.tag;
          }
        }
        if (k.fix_t_ns[i] - first > 2'000'000'000 && ts > warmup_s && k.los_anchors[i] >= 4 && k.error_2d_m[i] >= 0)
        {
          errors.push_back(k.error_2d_m[i]);
          tag_errors.push_back(k.error_2d_m[i]);
        }
      }
      const double tail = duration_s - double(k.fix_t_ns.back()) * 1e-9;
      if (tail > r.longest_gap_s) {
        r.longest_gap_s = tail;
        r.gap_tag = k.tag;
      }
      const auto m = moving.find(k.tag);
      if (m != moving.end() && m->second.second >= 3) rates.push_back(m->second.first / m->second.second);
      if (per_tag_lines) {
        const auto* v = sim.core().scheduler().tag(uwb::sim::kDeviceIdBase | k.tag);
        char view[128] = "  not scheduled";
        if (v != nullptr)
          std::snprintf(view, sizeof view, "  asked %.0f Hz slot %.1f Hz set %zu changes %u%s%s", v->asked_hz,
                        v->slot ? v->slot->rate_hz : 0.0, v->anchors.size(), v->set_changes, v->still ? " still" : "",
                        v->located ? "" : " unplaced");
        char line[400];
        std::snprintf(line, sizeof line,
                      "  tag %5u  fixes %5zu  moving Hz %5.2f  2-D err (>=4 LOS, %zu) p50 %.3f p95 %.3f m  "
                      "longest gap %.2f s  ranges %zu missing %zu",
                      unsigned(k.tag), k.fix_t_ns.size(),
                      (m != moving.end() && m->second.second >= 3) ? m->second.first / m->second.second : NAN,
                      tag_errors.size(), Quantile(tag_errors, 0.5), Quantile(tag_errors, 0.95), tag_gap,
                      size_t(k.ranges), size_t(k.missing));
        r.tag_lines.push_back(std::string(line) + view);
      }
    }
    r.updates_per_s = double(fixes_measured) / std::max(1e-9, duration_s - warmup_s);
    if (!rates.empty()) {
      r.moving_min = *std::min_element(rates.begin(), rates.end());
      r.moving_p10 = Quantile(rates, 0.1);
      r.moving_p50 = Quantile(rates, 0.5);
    }
    r.error_samples = errors.size();
    r.fix_latency_p50_ms = Quantile(fix_latency_ms, 0.5);
    r.fix_latency_p95_ms = Quantile(fix_latency_ms, 0.95);
    r.p50 = Quantile(errors, 0.5);
    r.p95 = Quantile(errors, 0.95);
    const auto& mc = world.counters();
    r.collision_loss = double(mc.collisions) / std::max<double>(1, double(mc.collisions + mc.frames_received));
    std::vector<double> lat;
    for (int64_t ns : sim.core().scheduler().ack_latencies_ns()) lat.push_back(double(ns) * 1e-6);
    if (!lat.empty()) {
      r.lat_p50_ms = Quantile(lat, 0.5);
      r.lat_p95_ms = Quantile(lat, 0.95);
      r.lat_max_ms = *std::max_element(lat.begin(), lat.end());
    }
    r.starved = sim.core().scheduler().plan().starved.size();
    r.planned_hz = sim.core().scheduler().plan().total_rate_hz;
    r.planned_slots = sim.core().scheduler().plan().slot_count;
    r.planned_tags = sim.core().scheduler().plan().tags.size();
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::filesystem::remove_all(dir);
  return r;
}

void Print(const std::string& scenario, const std::string& mode, const Result& r) {
  std::printf("%-22s %-8s tags %zu/%zu fixed  updates/s %7.1f  moving Hz min %5.2f p10 %5.2f p50 %5.2f  "
              "2-D err (>=4 LOS, %zu fixes) p50 %.3f p95 %.3f m  fix latency p50 %.0f p95 %.0f ms  "
              "longest gap %.2f s (tag %u)  "
              "collision loss %.2f %%  schedule latency p50 %.0f p95 %.0f max %.0f ms  starved %zu  "
              "plan %zu tags %.0f Hz in %u slots  wall %.1f s for %.0f s\n",
              scenario.c_str(), mode.c_str(), r.fixed, r.tags, r.updates_per_s, r.moving_min, r.moving_p10,
              r.moving_p50, r.error_samples, r.p50, r.p95, r.fix_latency_p50_ms, r.fix_latency_p95_ms, r.longest_gap_s, unsigned(r.gap_tag),
              100 * r.collision_loss, r.lat_p50_ms, r.lat_p95_ms, r.lat_max_ms, r.starved, r.planned_tags, r.planned_hz, unsigned(r.planned_slots), r.wall_s,
              r.sim_s);
  for (const std::string& line : r.tag_lines) std::printf("%s\n", line.c_str());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"site_scheduling_bench: per-tag scheduling on simulated sites (firmware + gateway core, sim time)"};
  std::string scenarios = "warehouse,warehouse-sparse";
  std::string modes = "site,per-tag";
  std::string dir = UWB_SCENARIO_DIR;
  double duration = 30, warmup = 10;
  uint32_t max_anchors = 5;  // the site setting's default
  bool capture = false, check = false, quiet = false, tag_lines = false;
  std::string seeds, filter_mode = "auto";
  app.add_option("--scenarios", scenarios, "comma-separated scenario names in --scenario-dir (or .toml paths)");
  app.add_option("--scenario-dir", dir, "where scenario names are looked up");
  app.add_option("--modes", modes, "comma-separated: site (site-wide TDMA), per-tag");
  app.add_option("--duration", duration, "simulated seconds per run")->check(CLI::Range(5.0, 3600.0));
  app.add_option("--warmup", warmup, "simulated seconds of enrolment left out of rates and errors");
  app.add_option("--max-anchors", max_anchors, "scheduling.max_anchors (3..8)")->check(CLI::Range(3, 8));
  app.add_flag("--capture", capture, "plan shared slots counting on the capture effect (scheduling.capture)");
  app.add_flag("--check", check, "exit 1 when a per-tag run misses the issue's targets");
  app.add_flag("--quiet", quiet, "no progress on stderr");
  app.add_option("--filter", filter_mode, "the site's filter mode: auto (3D, or fixed height under low coplanar anchors), 3d, fixed-height (at the first tag's height)")
      ->check(CLI::IsMember({"auto", "3d", "fixed-height"}));
  app.add_option("--seeds", seeds, "comma-separated [sim] seeds to run each scenario with (default: the scenario's)");
  app.add_flag("--tags", tag_lines, "also print one line per tag (fixes, moving rate, error, longest gap)");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::err);  // the gateway's enrolment and revision log of hundreds of boards
  if (warmup >= duration) {
    std::fprintf(stderr, "site_scheduling_bench: --warmup must be shorter than --duration\n");
    return 2;
  }
  bool missed = false;
  for (const std::string& name : Split(scenarios)) {
    const std::string path = name.find(".toml") != std::string::npos ? name : dir + "/" + name + ".toml";
    const uwb::sim::ScenarioOrError sc = uwb::sim::LoadScenario(path);
    if (!sc.ok()) {
      std::fprintf(stderr, "site_scheduling_bench: %s\n", sc.error().ToString().c_str());
      return 2;
    }
    std::vector<std::optional<uint64_t>> seed_list;
    for (const std::string& k : Split(seeds)) seed_list.push_back(std::stoull(k));
    if (seed_list.empty()) seed_list.push_back(std::nullopt);
    for (const std::optional<uint64_t>& seed : seed_list)
    for (const std::string& mode : Split(modes)) {
      uwb::sim::Scenario scenario = sc.scenario();
      uwb::sim::ScenarioOverrides overrides;
      overrides.seed = seed;
      uwb::sim::ApplyOverrides(overrides, scenario);
      const std::string label = seed ? scenario.name + " seed " + std::to_string(*seed) : scenario.name;
      if (mode != "site" && mode != "per-tag") {
        std::fprintf(stderr, "site_scheduling_bench: unknown mode '%s' (site, per-tag)\n", mode.c_str());
        return 2;
      }
      const bool per_tag = mode == "per-tag";
      const Result r = Run(scenario, SettingsFor(scenario, per_tag, capture, max_anchors, filter_mode), duration, warmup, !quiet,
                           tag_lines);
      Print(label, mode, r);
      if (!check || !per_tag) continue;
      std::vector<std::string> misses;
      if (!(r.lat_p95_ms <= 300)) misses.push_back("schedule latency p95 > 300 ms");
      if (sc.scenario().name == "warehouse") {
        if (!(r.moving_min >= 9.5)) misses.push_back("a moving tag below 9.5 Hz");
        if (!(r.p95 <= 0.15)) misses.push_back("p95 > 0.15 m");
        if (!(r.longest_gap_s <= 1.0)) misses.push_back("a gap > 1 s");
      }
      if (sc.scenario().name == "hall") {
        if (!(r.updates_per_s >= 2500)) misses.push_back("< 2500 updates/s");
        if (!(r.collision_loss < 0.01)) misses.push_back("collision loss >= 1 %");
        if (r.starved > 0) misses.push_back("starved tags");
      }
      for (const std::string& m : misses) std::printf("  MISSED %s: %s\n", label.c_str(), m.c_str());
      missed = missed || !misses.empty();
    }
  }
  return missed ? 1 : 0;
}
