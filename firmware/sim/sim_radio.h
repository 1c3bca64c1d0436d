// SimRadio: hal::Radio on the simulated Medium, behaving like a DW3000.
//
// Transmit: the digital RMARKER time is DelayedTxTime(requested) for a delayed TX (refused as
// late, kFailedPrecondition, if the preamble would have to start before now) or the next
// 512-tick boundary after now + SHR for an immediate one; TxTimestamp() = that + the configured
// TX antenna delay; the RMARKER leaves the antenna the board's TRUE TX antenna delay later.
// Receive: a frame is received only if the receiver was listening (StartReceive or rx_after_tx)
// when its preamble reached the antenna, stays locked on it to its last bit, the PHY matches and no
// other same-channel frame overlapped it (unless capture applies, see ChannelParams) and the PER
// draw passes. RxTimestamp() = floor(local ticks when the first path's RMARKER reached the antenna
// + TRUE RX antenna delay) - configured RX antenna delay. A frame overlapped, cut or failing the
// PER gives kReceiveFailed; a frame below the detection threshold, a frame on another channel or
// preamble code, or one that started before RX was enabled, is not seen at all.
// Timeouts count in the local clock and expire only if no preamble was locked on in time. After any
// RX event the receiver is off. A transmitting radio hears nothing. Idle() during a transmission
// cuts the frame (its receivers fail) and no kPacketSent follows.
//
// Events go synchronously to the RadioEventSink from the simulation thread. The SimRadio must
// outlive every event it scheduled (destroy it after the EventQueue stops running).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "firmware/hal/radio.h"
#include "firmware/sim/device_clock.h"
#include "firmware/sim/medium.h"

namespace uwb::sim {

inline constexpr uint16_t kNominalAntennaDelayTicks = 16385;

struct SimRadioParams {
  uint32_t id = 0;  // the board's short address (links, NLOS draws, traces)
  ClockParams clock;
  // The board's physical antenna delays, ticks (fractional allowed).
  double true_tx_antenna_delay_ticks = kNominalAntennaDelayTicks;
  double true_rx_antenna_delay_ticks = kNominalAntennaDelayTicks;
  // Antenna position at a simulated time (ps). Null: the origin.
  std::function<Eigen::Vector3d(int64_t)> position;
  // Constant path length added to every frame to or from this board, m: every range this board
  // takes part in reads this much long (an explicit LOS bias, on top of the antenna delays).
  double range_bias_m = 0;
  // The board initiates ranging (a tag): its receptions carry the channel's gross outliers
  // (ChannelParams::outlier_rate).
  bool initiator = false;
  // false: the radio has no power diagnostics; ReadRxDiagnostics() reports rx_dbm and fp_dbm as
  // NaN ("unknown"); the clock offset is still reported.
  bool diagnostics = true;
};

class SimRadio final : public hal::Radio {
 public:
  SimRadio(Medium& medium, SimRadioParams params);
  ~SimRadio() override;
  SimRadio(const SimRadio&) = delete;
  SimRadio& operator=(const SimRadio&) = delete;

  // hal::Radio
  void SetEventSink(hal::RadioEventSink* sink) override { sink_ = sink; }
  Status Configure(const hal::PhyConfig& phy) override;
  const hal::PhyConfig& phy() const override { return phy_; }
  void SetAntennaDelays(uint16_t tx_ticks, uint16_t rx_ticks) override;
  uint64_t DeviceTime() const override;
  Status Transmit(const uint8_t* payload, size_t len, const hal::TxRequest& request) override;
  Status StartReceive(uint32_t timeout_us) override;
  void Idle() override;
  size_t ReadRxFrame(uint8_t* out, size_t capacity) const override;
  uint64_t RxTimestamp() const override { return rx_timestamp_; }
  uint64_t TxTimestamp() const override { return tx_timestamp_; }
  hal::RxDiagnostics ReadRxDiagnostics() const override { return diagnostics_; }

  // Simulator side.
  // A radio that does not come up (the simulator's "UWBSIM:NO-RADIO" image, sim_boot_loader.h):
  // Configure, Transmit and StartReceive fail with kUnavailable until it is up again.
  void SetDown(bool down) {
    if (down) Idle();
    down_ = down;
  }
  bool down() const { return down_; }
  uint32_t id() const { return params_.id; }
  Eigen::Vector3d PositionAt(int64_t t_ps) const;
  DeviceClock& device_clock() const { return clock_; }
  const SimRadioParams& params() const { return params_; }
  uint16_t configured_tx_antenna_delay() const { return tx_antd_; }
  uint16_t configured_rx_antenna_delay() const { return rx_antd_; }
  // Last good arrival (for truth checks in tests): its link as the medium evaluated it.
  const Link& last_rx_link() const { return last_rx_link_; }

  // Called by the Medium.
  void OnArrivalStart(const std::shared_ptr<Arrival>& a);
  void OnArrivalEnd(const std::shared_ptr<Arrival>& a);

 private:
  enum class State : uint8_t { kIdle, kTxPending, kTransmitting, kRxDelay, kListening, kReceiving };
  void EnableRx(uint32_t timeout_us);
  void Deliver(hal::RadioEvent e);
  bool Hears(const AirFrame& f) const;
  void Finish(const Arrival& a);

  Medium& medium_;
  SimRadioParams params_;
  mutable DeviceClock clock_;
  hal::RadioEventSink* sink_ = nullptr;
  hal::PhyConfig phy_;
  uint16_t tx_antd_ = kNominalAntennaDelayTicks;
  uint16_t rx_antd_ = kNominalAntennaDelayTicks;

  State state_ = State::kIdle;
  bool down_ = false;
  uint64_t generation_ = 0;  // bumped whenever scheduled TX/RX events become stale
  std::shared_ptr<AirFrame> tx_frame_;
  std::shared_ptr<Arrival> locked_;
  std::vector<std::shared_ptr<Arrival>> active_;  // frames on the air at this antenna

  std::array<uint8_t, hal::kMaxFramePayloadBytes> rx_buf_{};
  size_t rx_len_ = 0;
  uint64_t rx_timestamp_ = 0;
  uint64_t tx_timestamp_ = 0;
  hal::RxDiagnostics diagnostics_;
  Link last_rx_link_;
};

}  // namespace uwb::sim
