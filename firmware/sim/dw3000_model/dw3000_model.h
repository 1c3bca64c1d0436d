// Dw3000Model: a register-level DW3000 seen from the SPI bus, for testing the real driver.
//
// The model implements the chip side of drivers::dw3000::SpiBus and RadioPins. It decodes the SPI
// transaction format of dw3000_regs.h (short and full address headers, read/write, masked AND-OR
// 8/16/32 writes, fast commands), holds the register file and the state machine
// (OFF -> INIT_RC -> IDLE_RC -> IDLE_PLL <-> TX/RX, SLEEP) and drives the IRQ line
// ((SYS_STATUS & SYS_ENABLE) != 0).
//
// The RF side is the board's SimRadio on the shared Medium: a TX fast command sends TX_BUFFER
// through it with the PHY decoded from CHAN_CTRL/TX_FCTRL/SYS_CFG/STS_CFG, the timing from DX_TIME
// (with the DW3000's 512-tick truncation) and the antenna delays from TX_ANTD/CIA_CONF; its events
// set SYS_STATUS, TX_TIME, RX_TIME, RX_FINFO, the RX buffer and the CIA diagnostic registers. So
// frames, timestamps, antenna delays, clock offsets and collisions are the same models as with
// SimRadio directly. The model takes over the SimRadio's event sink.
//
// Time: SPI transfers take no simulated time. Boot (IDLE_RC) and PLL lock complete after a fixed
// number of SYS_STATUS reads (kBootPolls, kPllLockPolls), the model's stand-in for the ~1 ms the
// real chip needs. The device clock runs on through sleep (the real chip's counter restarts on
// wake-up; not modelled).
//
// Interrupts: on a rising edge of the IRQ line the handler set with SetIrqHandler() runs, from the
// simulation thread: directly when the edge came from a radio event, or as an event at the same
// simulated time when it came from an SPI write (so the driver is never re-entered).
//
// Faults (faults(), take effect from the next transaction): see Dw3000Faults.
// Threading: simulation thread only. Ownership: references the SimRadio and EventQueue, which must
// outlive it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>

#include "firmware/drivers/dw3000/dw3000_regs.h"
#include "firmware/drivers/dw3000/spi_bus.h"
#include "firmware/hal/radio.h"
#include "firmware/sim/event_queue.h"
#include "firmware/sim/sim_radio.h"

namespace uwb::sim {

namespace dwregs = drivers::dw3000::regs;

inline constexpr uint32_t kBootPolls = 3;
inline constexpr uint32_t kPllLockPolls = 4;
inline constexpr uint32_t kPgfCalPolls = 2;
inline constexpr uint32_t kPgfCalResultOk = 0x00012345;  // any value but the failure code

// OTP contents (word address -> value, dw3000_regs.h kOtp*).
struct Dw3000Otp {
  uint32_t ldo_tune_lo = 0x88881A18, ldo_tune_hi = 0x00000088;
  uint32_t bias_tune = 0x000F0000;  // bias tune 0x0F in bits 20:16
  uint32_t part_id = 0x1A2B3C4D;
  uint32_t lot_id_lo = 0x00C0FFEE, lot_id_hi = 0x00000042;
  uint32_t xtal_trim = 0x23;  // 0 = not programmed
};

enum class MisoFault : uint8_t { kNone, kAllOnes, kAllZeros };
enum class RxFault : uint8_t { kNone, kPhr, kFcs, kSfdTimeout, kPreambleReject, kPreambleTimeout };

struct Dw3000Faults {
  MisoFault miso = MisoFault::kNone;  // every read returns 0xFF / 0x00, writes are lost (unplugged)
  bool pll_never_locks = false;       // CPLOCK never sets
  bool irq_stuck_high = false;        // the IRQ line reads high whatever SYS_STATUS says
  bool next_delayed_tx_late = false;  // one shot: the next delayed TX raises HPDWARN, nothing sent
  RxFault next_rx = RxFault::kNone;   // one shot: the next good reception ends in this error
  bool pgf_cal_fails = false;         // RX PGF calibration completes with the failure code
};

enum class Dw3000State : uint8_t { kOff, kInitRc, kIdleRc, kIdlePll, kTx, kRx, kSleep };

struct Dw3000ModelCounters {
  uint64_t transactions = 0;
  uint64_t bad_transactions = 0;  // malformed header / length for its mode
  uint64_t ignored_commands = 0;  // a fast command in a state that cannot run it
  uint64_t phy_reconfigurations = 0;
  uint64_t irq_edges = 0;
  std::array<uint64_t, 32> fast_commands{};
};

class Dw3000Model final : public drivers::dw3000::SpiBus,
                          public drivers::dw3000::RadioPins,
                          private hal::RadioEventSink {
 public:
  Dw3000Model(SimRadio& phy, EventQueue& queue, uint32_t dev_id = dwregs::kDevIdDw3110,
              const Dw3000Otp& otp = {}, bool has_wakeup_line = true);
  ~Dw3000Model();
  Dw3000Model(const Dw3000Model&) = delete;
  Dw3000Model& operator=(const Dw3000Model&) = delete;

  void SetIrqHandler(std::function<void()> handler) { irq_handler_ = std::move(handler); }
  Dw3000Faults& faults() { return faults_; }

  // SpiBus
  Status Transfer(const uint8_t* header, size_t header_len, const uint8_t* tx, uint8_t* rx,
                  size_t len) override;
  void SetSlowClock(bool slow) override { slow_clock_ = slow; }
  // RadioPins
  void SetReset(bool asserted) override;
  bool IrqLevel() const override;
  bool SetWakeup(bool high) override;

  // Inspection for tests (no side effects).
  Dw3000State state() const { return state_; }
  uint64_t Peek(const dwregs::Reg& r) const;
  hal::PhyConfig DecodedPhy() const;  // the PHY the registers describe
  const Dw3000ModelCounters& counters() const { return counters_; }
  bool slow_clock() const { return slow_clock_; }
  SimRadio& phy() { return phy_; }

 private:
  void OnRadioEvent(hal::RadioEvent e) override;
  void ResetRegisters();
  void ReadBytes(uint8_t file, uint16_t offset, uint8_t* out, size_t len);
  void WriteBytes(uint8_t file, uint16_t offset, const uint8_t* data, size_t len);
  void AfterWrite(uint8_t file, uint16_t offset, size_t len);
  void FastCommand(uint8_t cmd);
  void StartTx(bool delayed, bool w4r);
  void Set(const dwregs::Reg& r, uint64_t v);
  void StatusSet(uint32_t bits) { Set(dwregs::kSysStatus, Peek(dwregs::kSysStatus) | bits); }
  void FillRxDiagnostics();
  uint32_t RxTimeoutUs() const;
  void EnterSleep();
  void BeginWake();
  void UpdateIrq(bool defer);

  SimRadio& phy_;
  EventQueue& queue_;
  uint32_t dev_id_;
  Dw3000Otp otp_;
  bool has_wakeup_line_;
  Dw3000Faults faults_;
  Dw3000ModelCounters counters_;
  Dw3000State state_ = Dw3000State::kOff;
  std::array<std::array<uint8_t, 128>, 32> file_{};
  std::array<std::array<uint8_t, 128>, 32> aon_{};  // configuration saved for sleep
  std::array<uint8_t, dwregs::kBufferBytes> tx_buf_{};
  std::array<uint8_t, dwregs::kBufferBytes> rx_buf_{};
  uint32_t boot_polls_left_ = 0;
  uint32_t pll_polls_left_ = 0;
  bool pll_locking_ = false;
  uint32_t pgf_polls_left_ = 0;
  bool pgf_ldos_on_ = false;
  bool w4r_ = false;
  bool tx_err_ = false;  // a delayed TX came too close: SYS_STATE reads TXERR until TRXOFF
  bool irq_level_ = false;
  bool in_transfer_ = false;
  bool slow_clock_ = true;
  std::function<void()> irq_handler_;
};

}  // namespace uwb::sim
