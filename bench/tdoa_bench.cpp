// tdoa_bench: the TDoA positioning maths of core/tdoa (clock sync + TDoA multilateration) on the
// anchors of the shipped hall.toml (40 anchors on a 9 m ceiling) and paper-room.toml (5 anchors),
// 3 seeds each. Prints what it measured; asserts nothing. See docs/tdoa.md.
//
// What is simulated (not the full radio simulation: no firmware, no frames on the Medium, no
// collisions, no packet loss, LOS only):
//   clocks       one firmware/sim DeviceClock per anchor, the scenario's [sim] clock_ppm_spread
//                (offset uniform in +/- it) and clock_drift_ppm_per_sqrt_s (rate random walk, one
//                step per second), random 40-bit start values (counters wrap every 17.2 s);
//   propagation  firmware/sim Propagation of the scenario (walls, racks) to keep only LOS links;
//                arrival = true distance / c plus the Medium's RX timestamp noise
//                (range_noise_m * sqrt(2) per timestamp, Gaussian), stamps floored to whole ticks;
//                no power-dependent bias (the gateway would remove it with core/ranging's
//                PowerRangeBiasM, as for TWR) and no NLOS bias;
//   sync         the reference anchor (the one nearest the layout's centre) sends a sync frame every
//                100 ms (--sync-ms) carrying its exact TX stamp; every anchor hears it (the bench prints how
//                many links to the reference are weaker than the sensitivity + 6 dB: on a real site
//                those need a second reference or a relay, docs/tdoa.md);
//   tags         `--tags` (2000) blinks per seed at random positions at tag height (plan tag_height_m, or
//                1 m), at random times in the run; each blink is received by the nearest 8 LOS
//                anchors (paper-room: its 5); a position with fewer than 6 (paper-room 5) is drawn
//                again.
// Clock-sync residual: the error of converting a blink's RX stamp to reference time against the
// reference counter at that instant, without the blink's own RX noise: interpolated (the gateway
// waits for the next sync; its normal path) and extrapolated from the last sync (causal).
// Position error: 2-D fixed height (horizontal error) and 3-D with a height range [0, 3] m
// (the 3-D error), over all blinks; fixes that failed are counted. Solve time: wall time per
// SolveTdoa call on this machine (host build, double).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "core/tdoa/clock_sync.h"
#include "core/tdoa/tdoa_multilateration.h"
#include "core/time/device_time.h"
#include "firmware/sim/airtime.h"
#include "firmware/sim/device_clock.h"
#include "firmware/sim/propagation.h"
#include "firmware/sim/scenario.h"

namespace {

constexpr int64_t kPsPerS = 1'000'000'000'000;
double g_sync_period_s = 0.1;  // --sync-ms
constexpr double kDurationS = 30.0;

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / double(v.size()));
}

double P95(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(0.95 * double(v.size())))];
}

struct Reception {
  size_t anchor = 0;
  int64_t rx_true_ps = 0;
  long double stamp_unwrapped = 0;  // anchor counter (whole ticks)
  uwb::ReferenceTime interp, extrap;
  bool interp_ok = false, extrap_ok = false;
};

struct Blink {
  Eigen::Vector3d tag;
  std::vector<Reception> rx;
};

struct SeedResult {
  std::vector<double> sync_interp_ps, sync_extrap_ps;
  std::vector<double> sync_interp_sigma_ps;  // the conversion sigma ClockSync states
  std::vector<double> err2d, err3d;
  int fail2d = 0, fail3d = 0, unconverted = 0;
  double us2d = 0, us3d = 0;
  int weak_sync_links = 0;
  uint32_t sync_rejected = 0, sync_resets = 0;
  std::vector<double> err3d_h;
  std::string first_fail2d, first_fail3d;
};

SeedResult RunSeed(const uwb::sim::Scenario& sc, uint64_t seed, int tags, size_t want, size_t min_anchors) {
  SeedResult res;
  std::mt19937_64 rng(seed * 7919 + 17);
  const size_t n = sc.anchors.size();
  std::vector<Eigen::Vector3d> pos(n);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) centre += (pos[i] = sc.anchors[i].position);
  centre /= double(n);
  size_t ref = 0;
  for (size_t i = 1; i < n; ++i)
    if ((pos[i] - centre).head<2>().norm() < (pos[ref] - centre).head<2>().norm()) ref = i;

  const uwb::sim::Propagation prop(sc.channel, sc.walls, sc.obstacles, seed);
  const double ts_sigma_m = sc.channel.range_noise_m * std::sqrt(2.0);
  std::normal_distribution<double> unit(0, 1);

  std::vector<uwb::sim::DeviceClock> clocks;
  std::uniform_real_distribution<double> ppm(-sc.sim.clock_ppm_spread, sc.sim.clock_ppm_spread);
  for (size_t i = 0; i < n; ++i) {
    uwb::sim::ClockParams p;
    p.initial_ppm = ppm(rng);
    p.drift_ppm_per_sqrt_s = sc.sim.clock_drift_ppm_per_sqrt_s;
    p.start_ticks = rng() & uwb::kDeviceTimeMask;
    p.seed = uwb::sim::Mix64(seed * 1000 + i);
    clocks.emplace_back(p);
  }

  // Blinks: positions with enough LOS anchors, then their receptions at the nearest `want`.
  const double tag_z = sc.plan.given ? sc.plan.tag_height_m : 1.0;
  std::uniform_real_distribution<double> ux(0.5, sc.size_m.x() - 0.5), uy(0.5, sc.size_m.y() - 0.5);
  std::uniform_real_distribution<double> ut(0.5, kDurationS - 0.2);
  std::vector<Blink> blinks;
  while (static_cast<int>(blinks.size()) < tags) {
    Blink b;
    b.tag = Eigen::Vector3d(ux(rng), uy(rng), tag_z);
    std::vector<size_t> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t c) { return (pos[a] - b.tag).norm() < (pos[c] - b.tag).norm(); });
    std::vector<size_t> chosen;
    for (size_t i : order) {
      const uwb::sim::Link l = prop.Evaluate(b.tag, pos[i], 1, static_cast<uint32_t>(i + 2), sc.phy.channel);
      if (l.obstacles == 0 && prop.Detectable(l.rx_dbm)) chosen.push_back(i);
      if (chosen.size() == want) break;
    }
    if (chosen.size() < min_anchors) continue;
    const int64_t t_emit = static_cast<int64_t>(ut(rng) * double(kPsPerS));
    for (size_t i : chosen) {
      Reception r;
      r.anchor = i;
      const double path_m = (pos[i] - b.tag).norm() + ts_sigma_m * unit(rng);
      r.rx_true_ps = t_emit + static_cast<int64_t>(std::llround(path_m / uwb::kSpeedOfLight * 1e12));
      r.stamp_unwrapped = std::floor(clocks[i].TicksAt(r.rx_true_ps));
      b.rx.push_back(r);
    }
    blinks.push_back(std::move(b));
  }

  // Sync frames: reference TX stamp exact (a whole tick), anchors stamp the RX with noise.
  uwb::ClockSyncOptions opt;
  opt.sync_period_s = g_sync_period_s;
  opt.max_gap_s = 3.5 * g_sync_period_s;
  opt.timestamp_sigma_ticks = ts_sigma_m / uwb::kMetresPerDeviceTick;
  opt.rate_walk_ppm_per_sqrt_s = sc.sim.clock_drift_ppm_per_sqrt_s * std::sqrt(2.0);
  const int syncs = static_cast<int>(kDurationS / g_sync_period_s);
  for (size_t a = 0; a < n; ++a) {
    // This anchor's receptions, in time order.
    std::vector<Reception*> mine;
    for (Blink& b : blinks)
      for (Reception& r : b.rx)
        if (r.anchor == a) mine.push_back(&r);
    std::sort(mine.begin(), mine.end(), [](const Reception* x, const Reception* y) { return x->rx_true_ps < y->rx_true_ps; });
    if (a == ref) {  // the reference's own clock is reference time
      for (Reception* r : mine) {
        r->interp.ticks = r->extrap.ticks = uwb::WrapDeviceTime(static_cast<uint64_t>(r->stamp_unwrapped));
        r->interp_ok = r->extrap_ok = true;
      }
      continue;
    }
    const double dist = (pos[a] - pos[ref]).norm();
    const uwb::sim::Link sync_link = prop.Evaluate(pos[ref], pos[a], static_cast<uint32_t>(ref + 2),
                                                   static_cast<uint32_t>(a + 2), sc.phy.channel);
    if (sync_link.rx_dbm < sc.channel.sensitivity_dbm + 6) ++res.weak_sync_links;
    uwb::ClockSync cs;
    if (!cs.Configure(opt, dist).ok()) std::abort();
    size_t next = 0;     // first reception not yet extrapolated
    size_t pending = 0;  // first reception not yet interpolated (a rejected sync leaves them pending)
    for (int k = 0; k < syncs; ++k) {
      const int64_t t_k = static_cast<int64_t>(k * g_sync_period_s * double(kPsPerS)) + 1000;
      const long double tx_ticks = std::ceil(clocks[ref].TicksAt(t_k));
      const int64_t t_tx = clocks[ref].TimeAtTicks(tx_ticks);
      const double path_m = dist + ts_sigma_m * unit(rng);
      const int64_t t_rx = t_tx + static_cast<int64_t>(std::llround(path_m / uwb::kSpeedOfLight * 1e12));
      // Blinks before this sync: extrapolated from the last one, now; interpolated after it.
      size_t end = next;
      while (end < mine.size() && mine[end]->rx_true_ps < t_rx) ++end;
      for (size_t j = next; j < end; ++j) {
        const auto r = cs.ToReference(uwb::WrapDeviceTime(static_cast<uint64_t>(mine[j]->stamp_unwrapped)));
        if (r.ok()) {
          mine[j]->extrap = *r;
          mine[j]->extrap_ok = true;
        }
      }
      uwb::SyncObservation s;
      s.reference_tx_ticks = uwb::WrapDeviceTime(static_cast<uint64_t>(tx_ticks));
      s.local_rx_ticks = clocks[a].TimestampAt(t_rx);
      cs.AddSync(s).IgnoreError();  // a rejected sync is counted in cs.stats(); the bench reports failures below
      for (size_t j = pending; j < end; ++j) {
        const auto r = cs.ToReference(uwb::WrapDeviceTime(static_cast<uint64_t>(mine[j]->stamp_unwrapped)));
        if (r.ok() && r->interpolated) {
          mine[j]->interp = *r;
          mine[j]->interp_ok = true;
        }
      }
      next = end;
      // Receptions stay pending while the latest syncs were rejected (they are then after the last
      // accepted sync); once one is accepted they are interpolated or, if even older, given up.
      while (pending < end && (mine[pending]->interp_ok || cs.state() != uwb::ClockSyncState::kSynced ||
                               cs.ToReference(uwb::WrapDeviceTime(static_cast<uint64_t>(mine[pending]->stamp_unwrapped)))
                                       .status().code() == uwb::StatusCode::kOutOfRange))
        ++pending;
    }
    res.sync_rejected += cs.stats().rejected;
    res.sync_resets += cs.stats().resets;
    // Clock-sync residuals against the reference counter at the instant this stamp was read.
    for (Reception* r : mine) {
      const int64_t t_stamp = clocks[a].TimeAtTicks(r->stamp_unwrapped);
      const long double truth = std::fmod(clocks[ref].TicksAt(t_stamp), static_cast<long double>(uwb::kDeviceTimeWrap));
      const auto resid_ps = [&](const uwb::ReferenceTime& t) {
        long double d = static_cast<long double>(t.ticks) + t.fraction - truth;
        const long double wrap = static_cast<long double>(uwb::kDeviceTimeWrap);
        if (d > wrap / 2) d -= wrap;
        if (d < -wrap / 2) d += wrap;
        return static_cast<double>(d) * uwb::kDeviceTickSeconds * 1e12;
      };
      if (r->interp_ok) {
        res.sync_interp_ps.push_back(resid_ps(r->interp));
        res.sync_interp_sigma_ps.push_back(r->interp.sigma_ticks * uwb::kDeviceTickSeconds * 1e12);
      }
      if (r->extrap_ok) res.sync_extrap_ps.push_back(resid_ps(r->extrap));
    }
  }

  // TDoA fixes from the interpolated reference times.
  std::chrono::nanoseconds t2{0}, t3{0};
  int calls2 = 0, calls3 = 0;
  for (const Blink& b : blinks) {
    std::vector<uwb::Vector3> anchors;
    std::vector<double> arrivals, sigmas;
    const uwb::ReferenceTime* first = nullptr;
    for (const Reception& r : b.rx) {
      if (!r.interp_ok) continue;
      if (!first) first = &r.interp;
      anchors.push_back(pos[r.anchor]);
      arrivals.push_back(uwb::ReferenceTimeDiffTicks(r.interp, *first) * uwb::kMetresPerDeviceTick);
      const double conv_m = r.interp.sigma_ticks * uwb::kMetresPerDeviceTick;
      sigmas.push_back(std::sqrt(ts_sigma_m * ts_sigma_m + conv_m * conv_m));
    }
    if (anchors.size() < b.rx.size()) ++res.unconverted;
    uwb::TdoaInput in;
    in.anchor_positions = anchors.data();
    in.arrivals_m = arrivals.data();
    in.sigmas_m = sigmas.data();
    in.count = anchors.size();
    uwb::TdoaOptions o2;
    o2.fixed_height_mode = true;
    o2.fixed_height = b.tag.z();
    auto c0 = std::chrono::steady_clock::now();
    const auto s2 = uwb::SolveTdoa(in, o2);
    t2 += std::chrono::steady_clock::now() - c0;
    ++calls2;
    if (s2.ok()) {
      res.err2d.push_back((s2->position - b.tag).head<2>().norm());
    } else if (++res.fail2d == 1) {
      res.first_fail2d = s2.status().ToString();
    }
    uwb::TdoaOptions o3;
    o3.has_height_range = true;
    o3.z_min_m = 0;
    o3.z_max_m = 3;
    c0 = std::chrono::steady_clock::now();
    const auto s3 = uwb::SolveTdoa(in, o3);
    t3 += std::chrono::steady_clock::now() - c0;
    ++calls3;
    if (s3.ok()) {
      res.err3d.push_back((s3->position - b.tag).norm());
      res.err3d_h.push_back((s3->position - b.tag).head<2>().norm());
    } else if (++res.fail3d == 1) {
      res.first_fail3d = s3.status().ToString();
    }
  }
  res.us2d = std::chrono::duration<double, std::micro>(t2).count() / std::max(calls2, 1);
  res.us3d = std::chrono::duration<double, std::micro>(t3).count() / std::max(calls3, 1);
  return res;
}

void RunLayout(const char* name, int tags, size_t want, size_t min_anchors) {
  const uwb::sim::ScenarioOrError sc = uwb::sim::LoadScenario(std::string(UWB_SCENARIO_DIR) + "/" + name + ".toml");
  if (!sc.ok()) {
    std::fprintf(stderr, "tdoa_bench: %s\n", sc.error().ToString().c_str());
    return;
  }
  const uwb::sim::Scenario& s = sc.scenario();
  std::printf("%s: %zu anchors, clocks +/-%.0f ppm, walk %.3f ppm/sqrt(s), RX stamp noise %.1f cm (1 sigma), "
              "sync every %.0f ms, %d blinks per seed at the nearest %zu LOS anchors (>= %zu)\n",
              name, s.anchors.size(), s.sim.clock_ppm_spread, s.sim.clock_drift_ppm_per_sqrt_s,
              100 * s.channel.range_noise_m * std::sqrt(2.0), 1000 * g_sync_period_s, tags, want, min_anchors);
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    const SeedResult r = RunSeed(s, seed, tags, want, min_anchors);
    std::printf("  seed %llu  sync residual interp %6.1f ps rms (stated sigma %5.1f ps rms, %zu stamps)  extrap %6.1f ps rms  "
                "syncs rejected %u resets %u  weak sync links %d\n",
                static_cast<unsigned long long>(seed), Rms(r.sync_interp_ps), Rms(r.sync_interp_sigma_ps),
                r.sync_interp_ps.size(), Rms(r.sync_extrap_ps), r.sync_rejected, r.sync_resets, r.weak_sync_links);
    std::printf("    2-D fixed height  RMSE %5.1f cm  p95 %5.1f cm  failed %d  %5.1f us/fix  %s\n", 100 * Rms(r.err2d),
                100 * P95(r.err2d), r.fail2d, r.us2d, r.first_fail2d.c_str());
    std::printf("    3-D z in [0,3]    RMSE %5.1f cm  p95 %5.1f cm  (horizontal RMSE %5.1f cm)  failed %d  %5.1f us/fix  %s\n",
                100 * Rms(r.err3d), 100 * P95(r.err3d), 100 * Rms(r.err3d_h), r.fail3d, r.us3d, r.first_fail3d.c_str());
    std::printf("    blinks with a stamp not converted (dropped from the fix) %d\n", r.unconverted);
  }
}

void PrintAirtime() {
  uwb::hal::PhyConfig phy;  // the default configuration of the scenarios (ch 5, PRF64, 128 symbols, 6.8 Mb/s)
  const auto blink = uwb::sim::FrameAirtime(phy, 12);
  const auto sync = uwb::sim::FrameAirtime(phy, 20);
  const double guard_s = 20e-6;
  std::printf("airtime (firmware/sim/airtime.h, ch 5 PRF64 128-symbol preamble 6.8 Mb/s): blink 12 B PSDU %.0f us, "
              "sync 20 B PSDU %.0f us\n", 1e6 * blink.total_s, 1e6 * sync.total_s);
  const double sync_share = sync.total_s / g_sync_period_s;
  std::printf("  one channel: TDMA blinks (+%.0f us guard) %.0f /s, pure ALOHA at its optimum (18.4 %%) %.0f /s, "
              "sync frames take %.2f %% of the air per reference\n",
              1e6 * guard_s, (1 - sync_share) / (blink.total_s + guard_s), 0.184 / blink.total_s, 100 * sync_share);
}

}  // namespace

int main(int argc, char** argv) {
  int tags = 2000;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--tags") == 0) tags = std::max(10, std::atoi(argv[i + 1]));
    else if (std::strcmp(argv[i], "--sync-ms") == 0) g_sync_period_s = std::clamp(std::atof(argv[i + 1]), 10.0, 2000.0) / 1000;
  std::printf("tdoa_bench: core/tdoa clock sync + TDoA solver on simulated clocks and LOS propagation "
              "(not the radio simulation; see the header of bench/tdoa_bench.cpp)\n");
  PrintAirtime();
  RunLayout("hall", tags, 8, 6);
  RunLayout("paper-room", tags, 5, 5);
  return 0;
}
