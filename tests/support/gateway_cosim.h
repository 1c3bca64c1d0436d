// GatewayCosim: a simulated site (uwbsim's SimSite: the real firmware on the simulated DW3000
// medium) and the real gateway core (daemon/core GatewayCore over a real SQLite file) in one
// process, in lockstep on simulated time: no sockets, no threads, no sleeps, as fast as the host
// allows and the same on every run.
//
// What it is for: measuring what needs the gateway in the loop (per-tag scheduling, issue 12) in
// tests and in bench/ without real-time pacing. What it is not: a test of the UDP path or of uwbd's
// threads (tests/gateway/gateway_integration_test and `uwbsim --gateway` against uwbd do that).
//
// Wiring: every board's SimUdp sends into an uplink queue, the core's transport into a downlink
// queue; each datagram is delivered `link_latency_ns` after it was sent (one way). Store jobs run in
// order right after the event that submitted them (a store that keeps up). The gateway's clock is
// the simulated time: mono_ns = 5 s + sim time, wall_ns = a fixed epoch + sim time.
// Start(): opens <state_dir>/uwbd.db, imports the scenario's anchors as the survey (bound to their
// boards' device ids, like `uwbsim --write-survey`), stores `site_settings_json` as the "site"
// setting and the scenario's walls and boxes as the layout of a site holding every anchor (when
// `site_layout` is set),
// loads the core with enrolment `auto` and no approval caps, and boots every board un-provisioned
// (they enrol through the gateway).
// Host-only, test/bench-only. Not thread-safe.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/protocol/session_keys.h"
#include "daemon/core/gateway_core.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/store/store.h"
#include "firmware/app/board_observer.h"
#include "firmware/sim/scenario.h"
#include "firmware/sim/uwbsim/sim_site.h"

namespace uwb::testing {

// Where a scenario's tags can be, as an installer enters it in the site bounds: from the floor
// (0 m) to the room's height, or to 1 m below the lowest anchor when every anchor hangs above 2 m
// (ceiling mounts: the tags are below them). `ceiling` says which.
struct TagHeightRange {
  double z_min_m = 0;
  double z_max_m = 0;
  bool ceiling = false;
};
TagHeightRange TagHeightRangeOf(const sim::Scenario& scenario);

struct CosimOptions {
  std::string state_dir;            // must exist; uwbd.db is created in it
  std::string site_settings_json;   // the "site" setting (site_config.h); empty: the defaults
  GatewayCoreOptions core;          // registry.enroll is forced to auto, approval caps lifted
  bool calibrated = true;           // surveyed antenna delays (SiteOptions::calibrated_antenna_delays)
  int64_t step_ns = 1'000'000;      // lockstep: the world runs this long between gateway turns
  int64_t link_latency_ns = 5'000'000;  // one way, board <-> gateway
  bool site_layout = true;          // store the scenario's walls and boxes as the site's layout
  double los_range_m = 40.0;        // CosimTagTrack::los_anchors counts anchors up to this far
};

// One tag's view of the run, filled from the firmware's BoardObserver callbacks.
struct CosimTagTrack {
  uint16_t tag = 0;  // scenario id (the simulated board's id; not the short address the gateway gave)
  std::vector<int64_t> fix_t_ns;   // when the tag's EKF output each position (its own), simulated time
  // Horizontal error of each against the truth at the time the state refers to (TrackState::t_ns;
  // a board's clock is the simulated time), and how much later the tag had it (output time minus
  // state time: the ranges of a one-to-many round are complete only when the next round brings the
  // anchors' final-RX timestamps).
  std::vector<double> error_2d_m;
  std::vector<int64_t> fix_latency_ns;
  std::vector<uint8_t> los_anchors;  // anchors within los_range_m in line of sight (no wall or
                                     // obstacle on the link) from the true position at the state time
  std::vector<uint8_t> moving;       // 1: the true speed over the last 0.2 s was above 0.05 m/s
  uint64_t rounds = 0, ranges = 0, missing = 0;
};

class GatewayCosim final : private BoardObserver {
 public:
  GatewayCosim(const sim::Scenario& scenario, CosimOptions options);
  ~GatewayCosim();
  GatewayCosim(const GatewayCosim&) = delete;
  GatewayCosim& operator=(const GatewayCosim&) = delete;

  Status Start();
  // Runs until simulated time t_s (seconds since Start).
  void RunUntil(double t_s);
  double now_s() const;

  GatewayCore& core() { return *core_; }
  sim::SimSite& site() { return *site_; }
  Store& store() { return *store_; }
  MetricsRegistry& metrics() { return metrics_; }
  PositionHub& hub() { return hub_; }
  uint64_t DeviceId(size_t board) const;
  // Tracks by tag short address, in scenario order of the tags.
  const std::vector<CosimTagTrack>& tracks() const { return tracks_; }
  uint64_t uplinks() const { return uplinks_; }
  uint64_t downlinks() const { return downlinks_; }

 private:
  struct InFlight {
    int64_t due_ns;
    size_t board;
    std::vector<uint8_t> bytes;
  };
  class Transport;
  class Executor;
  class SimClock;

  void OnRound(uint16_t tag, const RoundResult& r, const float* corrected, int64_t t_ns, int64_t start_ns,
               int64_t end_ns) override;
  void OnTrack(uint16_t tag, const TrackState& state, const EpochQuality& quality) override;
  CosimTagTrack* TrackOf(uint16_t short_address);
  void Pump(int64_t sim_ns);

  sim::Scenario scenario_;
  CosimOptions options_;
  KeyPair key_;
  std::unique_ptr<SimClock> clock_;
  MetricsRegistry metrics_;
  PositionHub hub_{&metrics_};
  std::unique_ptr<Store> store_;
  std::unique_ptr<Executor> executor_;
  std::unique_ptr<Transport> transport_;
  std::unique_ptr<GatewayCore> core_;
  std::unique_ptr<sim::SimSite> site_;
  std::deque<InFlight> up_, down_;
  std::vector<CosimTagTrack> tracks_;
  std::vector<std::pair<uint32_t, Eigen::Vector3d>> anchors_;  // id, true position
  int64_t sim_ns_ = 0;
  int64_t next_tick_ns_ = 0;
  uint64_t uplinks_ = 0, downlinks_ = 0;
};

}  // namespace uwb::testing
