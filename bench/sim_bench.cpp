// sim_bench: what the firmware achieves on the simulated DW3000 channel (issue 3's numbers).
//   1. one-to-many DS-TWR round with the paper's 5 anchors: round time (poll preamble to end of the
//      final) and position updates/s of one tag ranging back to back;
//   2. TDMA channel capacity: N tags sharing the channel at 10 Hz each, updates/s and lost rounds;
//   3. offline speed-up of paper-room.toml (60 s) against real time on one core.
// Prints one line per measurement; exits non-zero if a target of the issue is missed.
#include <cstdio>
#include <string>

#include "firmware/sim/scenario.h"
#include "firmware/sim/uwbsim/offline_run.h"

namespace {

using namespace uwb::sim;

Scenario Load(const std::string& path) {
  ScenarioOrError s = LoadScenario(path);
  if (!s.ok()) {
    std::fprintf(stderr, "sim_bench: %s\n", s.error().ToString().c_str());
    std::exit(2);
  }
  return s.scenario();
}

// `tags` static tags on the paper's 1 m grid (x 2..6, y 2..8), tag ids from 0x100.
Scenario PaperGrid(const Scenario& room, int tags, double rate_hz) {
  Scenario s = room;
  s.tags.clear();
  for (int i = 0; i < tags; ++i) {
    ScenarioTag t;
    t.id = uint32_t(0x100 + i);
    t.motion.kind = MotionKind::kStatic;
    t.motion.points = {Eigen::Vector3d(2 + i % 5, 2 + (i / 5) % 7, 1.0 + 0.1 * (i / 35))};
    s.tags.push_back(t);
  }
  s.ranging.rate_hz = rate_hz;
  return s;
}

OfflineSummary Run(const Scenario& s, double seconds) {
  OfflineOptions o;
  o.duration_s = seconds;
  o.site.calibrated_antenna_delays = true;
  OfflineSummary sum;
  std::string error;
  if (!RunOffline(s, o, &sum, &error)) {
    std::fprintf(stderr, "sim_bench: %s\n", error.c_str());
    std::exit(2);
  }
  return sum;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : UWB_SCENARIO_DIR;
  const Scenario room = Load(dir + "/paper-room.toml");
  bool ok = true;

  // 1. One tag, back-to-back rounds: a 2.5 ms superframe with a single slot.
  {
    const OfflineSummary s = Run(PaperGrid(room, 1, 400), 10);
    std::printf("one-to-many round, 5 anchors: median %.3f ms, p99 %.3f ms (target <= 5 ms)\n",
                s.round_time_ms_median, s.round_time_ms_p99);
    std::printf("one tag back to back: %.1f position updates/s (target >= 100), %llu/%llu rounds lost\n",
                s.updates_per_s_total, static_cast<unsigned long long>(s.lost_rounds),
                static_cast<unsigned long long>(s.rounds));
    ok = ok && s.round_time_ms_p99 <= 5.0 && s.updates_per_s_total >= 100;
  }
  // 2. TDMA capacity at 10 Hz per tag.
  for (int tags : {30, 40}) {
    const OfflineSummary s = Run(PaperGrid(room, tags, 10), 20);
    const double lost = s.rounds ? 100.0 * double(s.lost_rounds) / double(s.rounds) : 100.0;
    std::printf("TDMA %d tags x 10 Hz: %.1f position updates/s total, %.3f %% rounds lost, "
                "%llu collisions, %llu frames\n",
                tags, s.updates_per_s_total, lost, static_cast<unsigned long long>(s.collisions),
                static_cast<unsigned long long>(s.frames));
    if (tags == 30) ok = ok && s.updates_per_s_total >= 290 && lost < 1.0;
  }
  // 3. Offline speed of the paper scenario.
  {
    const OfflineSummary s = Run(room, 60);
    const double speedup = s.sim_time_s / s.wall_time_s;
    std::printf("offline paper-room 60 s: %.3f s wall, %.0fx real time (target >= 50x); "
                "LOS range error %.4f +/- %.4f m\n",
                s.wall_time_s, speedup, s.range_error_m_mean, s.range_error_m_std);
    ok = ok && speedup >= 50;
  }
  // Warehouse (as shipped): many tags, obstacles.
  {
    const OfflineSummary s = Run(Load(dir + "/warehouse.toml"), 20);
    const double lost = s.rounds ? 100.0 * double(s.lost_rounds) / double(s.rounds) : 100.0;
    std::printf("warehouse 20 s: %.1f updates/s total over %zu tags, %.2f %% rounds with a missing "
                "range, %llu collisions, %.2f s wall\n",
                s.updates_per_s_total, s.updates_per_s.size(), lost,
                static_cast<unsigned long long>(s.collisions), s.wall_time_s);
  }
  std::printf("%s\n", ok ? "all targets met" : "TARGET MISSED");
  return ok ? 0 : 1;
}
