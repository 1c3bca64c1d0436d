// calibration_run_bench: the whole calibration run (issue 13) on simulated sites, the firmware boards
// and the gateway core in lockstep on simulated time (tests/support/gateway_cosim.h): uncalibrated
// boards (true delays spread +/-30 ticks around the nominal the survey holds), a run with 10 rounds.
// Prints per scenario and seed: anchors in the run, pairs heard / expected, the run's duration in
// site time (request to result), its ranging time, the combined (TX + RX) delay error rms before
// and after (the proposed registers against the boards' true delays, estimated anchors only) and
// the flags raised. Sites: paper-room (5 anchors), warehouse (all 28 anchors: the push travels in
// 2 parts, docs/protocol.md "Multi-part ConfigPush") and warehouse-30 (warehouse with 2 more
// anchors, in the north-west and south-east corners at 7.5 m: a 30-anchor run). Targets (issue
// 13): a 5-anchor run <= 20 s and a 30-anchor run <= 60 s of site time, delay rms error <= 2 ticks
// per register (<= 4 ticks combined TX + RX, the figure printed).
// Usage: calibration_run_bench [--seeds N]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <tuple>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/support/gateway_cosim.h"

namespace {

using namespace uwb;
using namespace uwb::testing;

double TrueError(sim::SimSite& site, uint64_t device, uint16_t reg) {
  for (size_t i = 0; i < site.size(); ++i) {
    if ((sim::kDeviceIdBase | site.platform(i).id()) != device) continue;
    const auto& p = site.platform(i).radio.params();
    return p.true_tx_antenna_delay_ticks + p.true_rx_antenna_delay_ticks - 2.0 * reg;
  }
  return NAN;
}

// `name`.toml, or for "warehouse-30" warehouse.toml with two more anchors.
int RunOne(const std::string& name, uint64_t seed) {
  const bool thirty = name == "warehouse-30";
  auto loaded = sim::LoadScenario(std::string(UWB_SCENARIO_DIR) + "/" + (thirty ? "warehouse" : name) + ".toml");
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s\n", loaded.error().ToString().c_str());
    return 1;
  }
  sim::Scenario sc = loaded.scenario();
  if (thirty) {
    for (const auto& [id, x, y] : {std::tuple{300u, 1.5, 28.5}, std::tuple{301u, 38.5, 1.5}}) {
      sim::ScenarioAnchor a;
      a.id = id;
      a.position = Eigen::Vector3d(x, y, 7.5);
      sc.anchors.push_back(a);
    }
  }
  sc.sim.seed = seed;
  sc.sim.antenna_delay_spread_ticks = 30;
  const std::string dir = std::filesystem::temp_directory_path() /
                          ("uwb-calib-bench-" + name + "-" + std::to_string(seed) + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  int rc = 0;
  {
    CosimOptions o;
    o.state_dir = dir;
    o.calibrated = false;
    GatewayCosim sim(sc, o);
    if (!sim.Start().ok()) return 1;
    sim.RunUntil(5.0);
    CalibrationOptions co;
    co.rounds = 10;
    std::string start_error;
    sim.core().StartCalibration(co, [&](Result<ControlReply> r) {
      if (!r.ok()) start_error = r.status().ToString();
    });
    const double t0 = sim.now_s();
    while (sim.now_s() < t0 + 120 && !(sim.core().calibration() && sim.core().calibration()->finished()) &&
           start_error.empty())
      sim.RunUntil(sim.now_s() + 0.05);
    const double run_s = sim.now_s() - t0;
    const CalibrationRun* run = sim.core().calibration();
    if (!start_error.empty() || run == nullptr || run->state() != CalibrationState::kDone) {
      std::printf("%-10s seed %llu: FAILED %s\n", name.c_str(), (unsigned long long)seed,
                  !start_error.empty() ? start_error.c_str() : run ? run->result().progress.message.c_str() : "no run");
      rc = 1;
    } else {
      const CalibrationResult& r = run->result();
      double b = 0, a = 0;
      int n = 0, flagged = 0;
      for (const CalibrationAnchorResult& x : r.anchors) {
        if (x.flags & calibration::kFlagSuspectPosition) ++flagged;
        if (!x.delay_estimated) continue;
        const double e0 = TrueError(sim.site(), x.current.device_id, x.current.antenna_delay_ticks);
        const double e1 = TrueError(sim.site(), x.current.device_id, x.proposed_delay_ticks);
        b += e0 * e0;
        a += e1 * e1;
        ++n;
      }
      std::printf("%-10s seed %llu: %zu anchors, pairs %u/%u, run %.2f s site time (ranging %.2f s, plan %.2f s: %u slots of %u us per %u us superframe), "
                  "delay error rms %.1f -> %.1f ticks combined (%.1f per register) over %d estimated, %d suspect, %zu problems\n",
                  name.c_str(), (unsigned long long)seed, r.anchors.size(), r.progress.pairs_heard,
                  r.progress.pairs_expected, run_s, r.progress.ranging_s, r.progress.plan.ranging_s,
                  r.progress.plan.slots_per_initiator, r.progress.plan.slot_length_us, r.progress.plan.superframe_period_us,
                  n ? std::sqrt(b / n) : NAN, n ? std::sqrt(a / n) : NAN, n ? 0.5 * std::sqrt(a / n) : NAN, n, flagged,
                  r.problems.size());
    }
  }
  std::filesystem::remove_all(dir);
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 3;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--seeds") == 0) seeds = std::atoi(argv[i + 1]);
  spdlog::set_level(spdlog::level::err);
  int rc = 0;
  for (const char* s : {"paper-room", "warehouse", "warehouse-30"})
    for (int k = 1; k <= seeds; ++k) rc |= RunOne(s, uint64_t(k));
  return rc;
}
