// FakeRadio: a scripted hal::Radio for state-machine tests (test-only, host).
//
// It records every Transmit/StartReceive/Idle call; the test sets the device time, the received
// frame, its RX timestamp and diagnostics, and then calls the state machine's OnEvent itself.
// TX timestamps follow the DW3000: a delayed TX leaves at DelayedTxTime(requested) and reports that
// plus the TX antenna delay; an immediate TX leaves at the next 512-tick boundary 200 us after now.
// A delayed TX less than 140 us (the PLEN128 SHR) ahead of now is refused as late.
#pragma once

#include <cstdint>
#include <vector>

#include "firmware/hal/radio.h"

namespace uwb::testing {

class FakeRadio final : public hal::Radio {
 public:
  struct TxRecord {
    std::vector<uint8_t> bytes;
    hal::TxRequest request;
    uint64_t timestamp = 0;  // what TxTimestamp() reports after this frame
  };

  void SetEventSink(hal::RadioEventSink* sink) override { sink_ = sink; }
  Status Configure(const hal::PhyConfig& phy) override {
    phy_ = phy;
    return Status::Ok();
  }
  const hal::PhyConfig& phy() const override { return phy_; }
  void SetAntennaDelays(uint16_t tx, uint16_t rx) override {
    tx_antd = tx;
    rx_antd = rx;
  }
  uint64_t DeviceTime() const override { return now_ticks & 0xFFFFFFFFFFull; }
  Status Transmit(const uint8_t* payload, size_t len, const hal::TxRequest& request) override;
  Status StartReceive(uint32_t timeout_us) override {
    ++start_receive_calls;
    listening = true;
    last_rx_timeout_us = timeout_us;
    return Status::Ok();
  }
  void Idle() override {
    ++idle_calls;
    listening = false;
  }
  size_t ReadRxFrame(uint8_t* out, size_t capacity) const override;
  uint64_t RxTimestamp() const override { return rx_timestamp; }
  uint64_t TxTimestamp() const override { return tx_timestamp; }
  hal::RxDiagnostics ReadRxDiagnostics() const override { return diagnostics; }

  // Script side.
  void SetRxFrame(const std::vector<uint8_t>& bytes, uint64_t timestamp,
                  const hal::RxDiagnostics& diag = {}) {
    rx_frame = bytes;
    rx_timestamp = timestamp;
    diagnostics = diag;
  }
  void Deliver(hal::RadioEvent e) {
    if (sink_ != nullptr) sink_->OnRadioEvent(e);
  }

  uint64_t now_ticks = 0;
  uint16_t tx_antd = 16385, rx_antd = 16385;
  bool refuse_next_tx = false;  // the next Transmit fails with kFailedPrecondition
  std::vector<TxRecord> sent;
  int start_receive_calls = 0;
  int idle_calls = 0;
  bool listening = false;
  uint32_t last_rx_timeout_us = 0;
  std::vector<uint8_t> rx_frame;
  uint64_t rx_timestamp = 0;
  uint64_t tx_timestamp = 0;
  hal::RxDiagnostics diagnostics;

 private:
  hal::RadioEventSink* sink_ = nullptr;
  hal::PhyConfig phy_;
};

}  // namespace uwb::testing
