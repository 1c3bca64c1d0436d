// Dw3000SimBoard: the real DW3000 driver over the register-level model, standing in for a board's
// direct SimRadio (uwbsim --radio dw3000). The model drives the board's SimRadio on the shared
// Medium; the firmware talks to driver(). The IRQ line calls the driver's OnIrq(), like the
// ESP32's GPIO ISR waking the firmware task.
//
// Ownership: references the SimRadio and EventQueue (must outlive it). Simulation thread only.
#pragma once

#include "firmware/drivers/dw3000/dw3000_radio.h"
#include "firmware/sim/dw3000_model/dw3000_model.h"

namespace uwb::sim {

class Dw3000SimBoard {
 public:
  Dw3000SimBoard(SimRadio& phy, EventQueue& queue) : model_(phy, queue), driver_(model_, model_) {
    model_.SetIrqHandler([this] { driver_.OnIrq(); });
  }
  ~Dw3000SimBoard() { driver_.SetEventSink(nullptr); }
  Dw3000SimBoard(const Dw3000SimBoard&) = delete;
  Dw3000SimBoard& operator=(const Dw3000SimBoard&) = delete;

  // Bring-up, then the PHY the board's SimRadio had (the scenario's).
  Status Init() {
    const hal::PhyConfig phy = model_.phy().phy();
    const Status s = driver_.Init();
    if (!s.ok()) return s;
    return driver_.Configure(phy);
  }
  drivers::dw3000::Dw3000Radio& driver() { return driver_; }
  Dw3000Model& model() { return model_; }

 private:
  Dw3000Model model_;
  drivers::dw3000::Dw3000Radio driver_;
};

}  // namespace uwb::sim
