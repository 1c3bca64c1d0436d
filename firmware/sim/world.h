// World: one simulated site built from a Scenario: the event queue, the radio medium and one
// Board (SimRadio + SimClock + SimStorage + SimFlash + SimBle + SimUdp + SimIo) per anchor and tag.
//
// Per board, drawn from the scenario seed (deterministic): crystal offset uniform in
// +/- sim.clock_ppm_spread (or clock_ppm), drifting by sim.clock_drift_ppm_per_sqrt_s; a random
// 40-bit start time; true antenna delays 16385 +/- sim.antenna_delay_spread_ticks (or the override);
// the board's range_bias_m; power diagnostics as sim.diagnostics. Tags are the ranging initiators
// (they receive the channel's gross outliers).
// Every radio starts configured with the scenario PHY and the NOMINAL antenna delays (16385, what
// an uncalibrated board believes); the firmware or a test sets calibrated ones with
// SetAntennaDelays(). Anchors stand still; tags follow their motion (Truth).
//
// Usage (uwbsim): World w(scenario); attach firmware to w.board(i).radio / .clock / ...;
// w.RunUntil(t_ps) or w.queue().Step(); read w.counters() and w.TruthAt(id, t_ps).
// Not thread-safe: one simulation thread. Boards live as long as the World.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "firmware/sim/event_queue.h"
#include "firmware/sim/medium.h"
#include "firmware/sim/scenario.h"
#include "firmware/sim/sim_ble.h"
#include "firmware/sim/sim_clock.h"
#include "firmware/sim/sim_flash.h"
#include "firmware/sim/sim_io.h"
#include "firmware/sim/sim_radio.h"
#include "firmware/sim/sim_storage.h"
#include "firmware/sim/sim_udp.h"

namespace uwb::sim {

enum class BoardRole : uint8_t { kAnchor, kTag };

struct Board {
  Board(Medium& medium, EventQueue& queue, SimRadioParams params, BoardRole r)
      : role(r), radio(medium, std::move(params)), clock(queue) {}

  BoardRole role;
  SimRadio radio;
  SimClock clock;
  SimStorage storage;
  SimFlash flash;
  SimBle ble;
  SimUdp udp;
  SimIo io;
  // What the board is told about itself: anchors get their surveyed position (true + survey
  // error); tags their start position.
  Eigen::Vector3d configured_position{0, 0, 0};

  uint32_t id() const { return radio.id(); }
};

class World {
 public:
  explicit World(const Scenario& scenario);
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  ~World();

  const Scenario& scenario() const { return scenario_; }
  EventQueue& queue() { return queue_; }
  Medium& medium() { return *medium_; }
  const MediumCounters& counters() const { return medium_->counters(); }
  int64_t now_ps() const { return queue_.now_ps(); }
  void RunUntil(int64_t t_ps) { queue_.RunUntil(t_ps); }

  // Boards: anchors first (scenario order), then tags.
  size_t board_count() const { return boards_.size(); }
  Board& board(size_t i) { return *boards_[i]; }
  Board* FindBoard(uint32_t id);

  // True antenna position of board `id` at t_ps (anchors: fixed; tags: their motion).
  std::optional<Eigen::Vector3d> TruthAt(uint32_t id, int64_t t_ps);

 private:
  Scenario scenario_;
  EventQueue queue_;
  std::unique_ptr<Medium> medium_;
  Truth truth_;
  std::vector<std::unique_ptr<Board>> boards_;
};

}  // namespace uwb::sim
