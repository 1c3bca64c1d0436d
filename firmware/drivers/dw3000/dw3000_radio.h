// Dw3000Radio: hal::Radio for a Qorvo DW3000 (DW3110/DW3120, as on the DWM3000 module) over SpiBus
// and RadioPins. Portable C++ under the MCU rules: no heap, no exceptions, no blocking waits.
//
// Life cycle: construct, Init() (bring-up: reset, IDLE_RC, DEV_ID, OTP, PLL lock, RX PGF
// calibration; every step polls
// at most Dw3000Options::max_polls times and fails with a Status naming the step and the value it
// read), Configure(), then the hal::Radio calls. Sleep()/Wake() keep the configuration (the chip's
// AON array restores it; the driver checks CHAN_CTRL after wake and rewrites the configuration if
// it did not survive).
//
// Interrupts: the platform's ISR on the IRQ line wakes the driver's context, which calls OnIrq().
// OnIrq() reads SYS_STATUS, turns it into hal::RadioEvents (TXFRS -> kPacketSent, RXFCG ->
// kPacketReceived, RXPTO/RXFTO -> kReceiveTimeout, PHR/FCS/SFD-timeout/sync-loss/rejection ->
// kReceiveFailed after a TRXOFF that re-arms the receiver state cleanly) and clears exactly the
// bits it handled. Poll() does the same without looking at the IRQ line (for a stuck or unwired
// IRQ). An IRQ line that stays high with no enabled event for kStuckIrqLimit calls is reported in
// health(); the driver keeps working through Poll().
//
// Time: 40-bit device ticks (15.65 ps) as in hal/radio.h. DeviceTime() reads SYS_TIME, which holds
// bits [39:8] of the counter: its resolution is 256 ticks (the chip ignores bit 0 too, so 512).
//
// Status messages with values are formatted into a buffer owned by the driver: on the MCU the
// returned Status points at it (valid until the next failure); host builds copy the text.
// Threading: not thread-safe; one execution context (hal/radio.h). Owns nothing it is given.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/common/status.h"
#include "firmware/drivers/dw3000/dw3000_regs.h"
#include "firmware/drivers/dw3000/dw3000_spi.h"
#include "firmware/drivers/dw3000/spi_bus.h"
#include "firmware/hal/radio.h"

namespace uwb::drivers::dw3000 {

struct Dw3000Options {
  uint32_t max_polls = 2000;  // per bring-up / wake step (each poll is one SPI read)
  uint16_t tx_antenna_delay = 16385;
  uint16_t rx_antenna_delay = 16385;
};

// What bring-up read from the OTP.
struct OtpInfo {
  uint32_t dev_id = 0;
  uint32_t part_id = 0;
  uint64_t lot_id = 0;
  uint32_t ldo_tune_lo = 0, ldo_tune_hi = 0;
  uint8_t bias_tune = 0;
  uint8_t xtal_trim = 0;       // what was written to XTAL
  bool xtal_trim_from_otp = false;  // false: OTP empty, the default trim was used
};

inline constexpr uint32_t kStuckIrqLimit = 8;
inline constexpr size_t kStatusMessageBytes = 160;  // longest formatted Status message + 1

class Dw3000Radio final : public hal::Radio {
 public:
  Dw3000Radio(SpiBus& spi, RadioPins& pins, const Dw3000Options& options = {});
  Dw3000Radio(const Dw3000Radio&) = delete;
  Dw3000Radio& operator=(const Dw3000Radio&) = delete;

  // Bring-up. OK leaves the chip in IDLE_PLL, configured with phy() and the antenna delays.
  Status Init();
  const OtpInfo& otp() const { return otp_; }
  bool ready() const { return ready_; }

  // Interrupt service (see above).
  void OnIrq();
  void Poll();
  // OK, or the last persistent fault seen outside a call's return value (stuck IRQ, a SYS_STATUS
  // read with reserved bits set, SPI error, CheckAlive() failure). Init() clears it.
  const Status& health() const { return health_; }
  // Reads DEV_ID and compares it with bring-up's (for a periodic watchdog); the failure also
  // goes to health(). Recovery is Init().
  Status CheckAlive();

  // Deep sleep with the configuration saved to the AON array; Wake() brings it back to IDLE_PLL.
  Status Sleep();
  Status Wake();
  bool asleep() const { return asleep_; }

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

  // Counters for tests and the console.
  struct Counters {
    uint32_t rx_errors = 0;      // PHR/FCS/SFD/sync-loss/rejection events
    uint32_t late_tx = 0;
    uint32_t spurious_irqs = 0;  // IRQ high with no enabled event
  };
  const Counters& counters() const { return counters_; }

 private:
  Status Fail(StatusCode code, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
  Status FailInto(char* buf, StatusCode code, const char* fmt, ...) __attribute__((format(printf, 4, 5)));
  Status PollStatus(uint32_t mask, const char* step);
  Status BringUp();
  Status ReadOtp();
  Status LockPll();
  Status CalibratePgf(const char* step);
  void ApplyPhy(const hal::PhyConfig& phy);
  Status EncodeRxTimeout(uint32_t timeout_us, uint32_t* pretoc) const;
  void Service(bool from_irq);
  void HandleRxGood();
  void ClearStatus(uint32_t bits);
  uint32_t OtpRead(uint16_t address);
  void Deliver(hal::RadioEvent e);

  mutable Dw3000Spi spi_;
  RadioPins& pins_;
  Dw3000Options options_;
  hal::RadioEventSink* sink_ = nullptr;
  hal::PhyConfig phy_;
  OtpInfo otp_;
  bool ready_ = false;
  bool asleep_ = false;
  bool tx_pending_ = false;
  bool in_service_ = false;
  uint32_t stuck_count_ = 0;
  uint16_t tx_antd_;
  uint16_t rx_antd_;
  Status health_;
  Counters counters_;

  std::array<uint8_t, hal::kMaxPsduBytes> rx_buf_{};
  size_t rx_len_ = 0;
  uint64_t rx_timestamp_ = 0;
  uint64_t tx_timestamp_ = 0;
  hal::RxDiagnostics diagnostics_;
  bool has_wakeup_ = false;
  char message_[kStatusMessageBytes] = {};
  char health_message_[kStatusMessageBytes] = {};
};

}  // namespace uwb::drivers::dw3000
