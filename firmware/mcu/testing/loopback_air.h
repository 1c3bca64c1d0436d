// LoopbackAir: a few in-memory radios and timers on one time base, for the MCU exchange image
// (firmware/mcu/testing/tag_exchange_main.cpp). Fixed size, no heap: it runs on bare metal where the
// simulator's medium (firmware/sim, std::vector and friends) does not.
//
// Model (deliberately small; the simulator is the accurate one):
//   * one time base in picoseconds; each radio's 40-bit device time is that time in DW3000 ticks plus
//     its own epoch (no clock offset between radios: the clock-offset diagnostic is 0);
//   * airtime from firmware/sim/airtime.h; an immediate TX puts its RMARKER on the first 512-tick
//     boundary 200 us after the call, a delayed one at DelayedTxTime(requested), refused as late when
//     its preamble would have started before now; TX timestamp = RMARKER + TX antenna delay;
//   * antenna delays are real delays: the frame leaves the antenna TX antenna delay after its digital
//     RMARKER and reaches every other radio's antenna distance / c later; the receiver's digital
//     RMARKER is RX antenna delay after that, so its RX timestamp is the antenna arrival time;
//   * a radio that is listening when the preamble arrives receives the frame; a second
//     preamble arriving during that reception corrupts both (kReceiveFailed at the end);
//     StartReceive(timeout) ends in kReceiveTimeout when no preamble came in time; rx_after_tx
//     enables the receiver rx_after_tx_delay_us after the frame;
//   * diagnostics of a received frame: the fixed values of Settings (rx/fp power).
// Threading: one execution context; events are delivered from Run(), never from inside a call.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "firmware/hal/clock.h"
#include "firmware/hal/radio.h"

namespace uwb::mcu {

class LoopbackAir;

class LoopbackRadio final : public hal::Radio {
 public:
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

  uint32_t frames_sent() const { return frames_sent_; }
  uint32_t frames_received() const { return frames_received_; }

 private:
  friend class LoopbackAir;
  enum class State : uint8_t { kOff, kListening, kReceiving, kTransmitting };

  LoopbackAir* air_ = nullptr;
  size_t index_ = 0;
  double x_ = 0, y_ = 0, z_ = 0;
  uint64_t epoch_ticks_ = 0;
  hal::RadioEventSink* sink_ = nullptr;
  hal::PhyConfig phy_;
  uint16_t tx_antd_ = 16385, rx_antd_ = 16385;
  State state_ = State::kOff;
  uint32_t generation_ = 0;  // bumped on every state change: stale scheduled events are dropped
  bool rx_corrupt_ = false;
  std::array<uint8_t, hal::kMaxFramePayloadBytes> rx_frame_{};
  size_t rx_len_ = 0;
  uint64_t rx_timestamp_ = 0, tx_timestamp_ = 0;
  hal::RxDiagnostics diagnostics_;
  uint32_t frames_sent_ = 0, frames_received_ = 0;
};

// A hal::Clock on the air's time base, one per node.
class LoopbackClock final : public hal::Clock {
 public:
  int64_t NowNs() const override;
  void SetTimerSink(hal::TimerSink* sink) override { sink_ = sink; }
  void SetTimer(int64_t deadline_ns) override;
  void CancelTimer() override;

 private:
  friend class LoopbackAir;
  LoopbackAir* air_ = nullptr;
  hal::TimerSink* sink_ = nullptr;
  uint32_t generation_ = 0;
};

class LoopbackAir {
 public:
  static constexpr size_t kMaxRadios = 8;
  static constexpr size_t kMaxPending = 96;
  static constexpr size_t kMaxFrames = 16;

  struct Settings {
    float rx_dbm = -77.0f;  // reported RX power (the range-bias curve's zero, core/ranging/range_bias.h)
    float fp_dbm = -79.0f;  // first-path power: 2 dB below, line of sight
  };
  explicit LoopbackAir(const Settings& settings) : settings_(settings) {}

  // A radio at (x, y, z) metres whose device time starts at epoch_ticks; nullptr when full.
  LoopbackRadio* AddRadio(double x, double y, double z, uint64_t epoch_ticks);
  // A clock on this air's time; nullptr when full.
  LoopbackClock* AddClock();

  int64_t now_ps() const { return now_ps_; }
  // Delivers every scheduled event up to `end_ps` in time order (then now = end_ps). False when the
  // event table overflowed (a bug of the model's sizing: the run is invalid).
  bool Run(int64_t end_ps);

 private:
  friend class LoopbackRadio;
  friend class LoopbackClock;
  enum class Kind : uint8_t { kPreamble, kRxEnd, kTxEnd, kRxTimeout, kRxEnable, kTimer };
  struct Pending {
    bool used = false;
    Kind kind = Kind::kTimer;
    int64_t at_ps = 0;
    uint32_t order = 0;
    size_t target = 0;       // radio index (clock index for kTimer)
    uint32_t generation = 0;
    size_t frame = 0;        // kPreamble, kRxEnd
    int64_t rmarker_ps = 0;  // kPreamble: arrival of the RMARKER; kRxEnd: the same
    uint32_t timeout_us = 0; // kRxEnable; kTxEnd: the receive-after-transmit timeout
    bool rx_after = false;   // kTxEnd: receive after transmit
    uint32_t rx_delay_us = 0;
    size_t sender = 0;       // kPreamble: whose frame, and its generation when sent (an aborted
    uint32_t sender_generation = 0;  // delayed TX never reaches the air)
  };
  struct Frame {
    std::array<uint8_t, hal::kMaxFramePayloadBytes> bytes{};
    size_t len = 0;
  };

  void Schedule(const Pending& p);
  void Dispatch(const Pending& p);
  void Listen(LoopbackRadio* r, uint32_t timeout_us);
  uint64_t TicksAt(const LoopbackRadio& r, int64_t ps) const;
  int64_t PsOfTicksFromNow(const LoopbackRadio& r, uint64_t ticks) const;
  Status Transmit(LoopbackRadio* r, const uint8_t* payload, size_t len, const hal::TxRequest& req);

  Settings settings_;
  int64_t now_ps_ = 0;
  uint32_t order_ = 0;
  bool overflow_ = false;
  std::array<LoopbackRadio, kMaxRadios> radios_{};
  size_t radio_count_ = 0;
  std::array<LoopbackClock, kMaxRadios> clocks_{};
  size_t clock_count_ = 0;
  std::array<Pending, kMaxPending> pending_{};
  std::array<Frame, kMaxFrames> frames_{};
  size_t next_frame_ = 0;
};

}  // namespace uwb::mcu
