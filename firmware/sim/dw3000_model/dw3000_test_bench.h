// Test bench: boards of SimRadio + Dw3000Model + Dw3000Radio on one Medium (tests only).
#pragma once

#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "firmware/drivers/dw3000/dw3000_radio.h"
#include "firmware/sim/dw3000_model/dw3000_model.h"
#include "firmware/sim/medium.h"
#include "firmware/sim/radio_event_log_testutil.h"
#include "firmware/sim/sim_radio.h"

namespace uwb::sim {

struct DwBoard {
  DwBoard(Medium& medium, EventQueue& q, const SimRadioParams& params, uint32_t dev_id,
          const Dw3000Otp& otp, bool wakeup_line)
      : phy(medium, params), model(phy, q, dev_id, otp, wakeup_line), driver(model, model) {
    log.q = &q;
    driver.SetEventSink(&log);
    model.SetIrqHandler([this] { driver.OnIrq(); });
  }
  SimRadio phy;
  Dw3000Model model;
  drivers::dw3000::Dw3000Radio driver;
  RadioEventLog log;
};

class DwBench {
 public:
  explicit DwBench(const ChannelParams& channel = QuietChannel(), uint64_t seed = 7)
      : medium(q, channel, {}, {}, seed) {}
  DwBoard& Add(uint32_t id, Eigen::Vector3d pos, double ppm = 0, uint64_t start_ticks = 0,
               uint32_t dev_id = drivers::dw3000::regs::kDevIdDw3110, const Dw3000Otp& otp = {},
               bool wakeup_line = true) {
    SimRadioParams rp;
    rp.id = id;
    rp.clock.initial_ppm = ppm;
    rp.clock.start_ticks = start_ticks;
    rp.clock.seed = id;
    rp.position = [pos](int64_t) { return pos; };
    boards.push_back(std::make_unique<DwBoard>(medium, q, rp, dev_id, otp, wakeup_line));
    return *boards.back();
  }
  void RunFor(double seconds) { q.RunUntil(q.now_ps() + static_cast<int64_t>(seconds * 1e12)); }

  EventQueue q;
  Medium medium;
  std::vector<std::unique_ptr<DwBoard>> boards;
};

}  // namespace uwb::sim
