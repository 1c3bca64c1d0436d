#include "firmware/sim/world.h"

#include <cmath>
#include <random>

#include "core/time/device_time.h"

namespace uwb::sim {

World::World(const Scenario& scenario)
    : scenario_(scenario),
      medium_(std::make_unique<Medium>(queue_, scenario_.channel, scenario_.walls, scenario_.obstacles,
                                       scenario_.sim.seed)),
      truth_(scenario_) {
  const SimSettings& s = scenario_.sim;
  auto make_params = [&](const ScenarioBoard& b) {
    std::mt19937_64 rng(Mix64(s.seed ^ Mix64(0xB0A2Dull + b.id)));
    std::uniform_real_distribution<double> ppm(-s.clock_ppm_spread, s.clock_ppm_spread);
    std::uniform_real_distribution<double> antd(-s.antenna_delay_spread_ticks, s.antenna_delay_spread_ticks);
    SimRadioParams p;
    p.id = b.id;
    const double drawn_ppm = ppm(rng);
    p.clock.initial_ppm = b.clock_ppm.value_or(drawn_ppm);
    p.clock.drift_ppm_per_sqrt_s = s.clock_drift_ppm_per_sqrt_s;
    p.clock.max_abs_ppm = 20;
    p.clock.start_ticks = rng() & kDeviceTimeMask;
    p.clock.seed = rng();
    const double dtx = antd(rng), drx = antd(rng);
    p.true_tx_antenna_delay_ticks = b.tx_antenna_delay_ticks.value_or(kNominalAntennaDelayTicks + dtx);
    p.true_rx_antenna_delay_ticks = b.rx_antenna_delay_ticks.value_or(kNominalAntennaDelayTicks + drx);
    p.range_bias_m = b.range_bias_m;
    p.diagnostics = s.diagnostics;
    return p;
  };
  auto finish = [&](Board& board) {
    board.radio.Configure(scenario_.phy).IgnoreError();  // ignored: validated by the scenario loader
    board.radio.SetAntennaDelays(kNominalAntennaDelayTicks, kNominalAntennaDelayTicks);
  };
  for (const ScenarioAnchor& a : scenario_.anchors) {
    SimRadioParams p = make_params(a);
    const Eigen::Vector3d pos = a.position;
    p.position = [pos](int64_t) { return pos; };
    boards_.push_back(std::make_unique<Board>(*medium_, queue_, std::move(p), BoardRole::kAnchor));
    boards_.back()->configured_position = a.position + a.survey_error_m;
    finish(*boards_.back());
  }
  for (const ScenarioTag& t : scenario_.tags) {
    SimRadioParams p = make_params(t);
    p.initiator = true;
    std::shared_ptr<TagMotion> m = truth_.motion(t.id);
    p.position = [m](int64_t t_ps) { return m->PositionAt(static_cast<double>(t_ps) * 1e-12); };
    boards_.push_back(std::make_unique<Board>(*medium_, queue_, std::move(p), BoardRole::kTag));
    boards_.back()->configured_position = m->PositionAt(0);
    finish(*boards_.back());
  }
}

World::~World() {
  // Boards go before the queue so that no event runs against a destroyed board (none can run:
  // the queue only runs inside RunUntil/Step).
  boards_.clear();
}

Board* World::FindBoard(uint32_t id) {
  for (auto& b : boards_) {
    if (b->id() == id) return b.get();
  }
  return nullptr;
}

std::optional<Eigen::Vector3d> World::TruthAt(uint32_t id, int64_t t_ps) {
  Board* b = FindBoard(id);
  if (!b) return std::nullopt;
  return b->radio.PositionAt(t_ps);
}

}  // namespace uwb::sim
