// Offline mode of uwbsim: run a scenario as fast as possible with preconfigured boards and no
// gateway, and record what the tags measured.
//
// Files written to OfflineOptions::out_dir (when not empty), formats in docs/formats.md:
//   ranges.csv     t_ns,tag,anchor,range_m,rx_dbm,fp_dbm   every OK range the tags fed their EKF
//                  (rx_dbm and fp_dbm empty when the scenario has [sim] diagnostics = false)
//   truth.csv      t_ns,tag,x,y,z                          true tag position at each ranging epoch
//   positions.csv  the tags' own EKF output (sdk/uwbctl/replay/positions_csv.h, as replay writes)
//   anchors.csv    id,x,y,z                                 surveyed anchors (input for uwbctl replay)
//   summary.json   SummaryJson()
// Ids are written as 0x-prefixed hex of the short address (e.g. 0x02).
// Host-only. Not thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "firmware/sim/scenario.h"
#include "firmware/sim/uwbsim/sim_site.h"

namespace uwb::sim {

struct OfflineOptions {
  double duration_s = 60;
  std::string out_dir;  // empty: no files
  SiteOptions site;
  // Called about once per wall second with (simulated s, duration s); may be empty.
  std::function<void(double, double)> progress;
};

struct OfflineSummary {
  double sim_time_s = 0;
  double wall_time_s = 0;
  double round_time_ms_median = 0;
  double round_time_ms_p99 = 0;
  std::vector<std::pair<uint32_t, double>> updates_per_s;  // per tag: EKF position updates / s
  double updates_per_s_total = 0;
  uint64_t frames = 0;
  uint64_t collisions = 0;
  uint64_t rounds = 0;          // rounds that delivered ranges
  uint64_t lost_rounds = 0;     // of those, rounds in which at least one ranged anchor gave none
  uint64_t ranges = 0;          // OK ranges
  uint64_t los_ranges = 0;
  double range_error_m_mean = 0;  // LOS ranges minus true distance
  double range_error_m_std = 0;
  uint64_t nlos_ranges = 0;       // OK ranges whose link crossed an obstacle at the epoch
  double nlos_bias_m_min = 0;     // of those: the channel's NLOS bias (Link::nlos_bias_m)
  double nlos_bias_m_mean = 0;
  double nlos_bias_m_max = 0;
};

// Runs the scenario; false with `*error` set when the site cannot boot or a file cannot be written.
bool RunOffline(const Scenario& scenario, const OfflineOptions& options, OfflineSummary* summary,
                std::string* error);

std::string SummaryJson(const OfflineSummary& s);
// "0x02"-style id of a short address.
std::string HexId(uint32_t id);

}  // namespace uwb::sim
