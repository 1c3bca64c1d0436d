// SpiBus and RadioPins: what the DW3000 driver needs from the platform (ESP32 spi_master + GPIO on
// the board, the register-level model in the simulator).
//
// Threading: not thread-safe; the driver calls them from its one execution context. Memory: no
// allocation. Neither call blocks beyond the SPI transfer itself.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"

namespace uwb::drivers::dw3000 {

// A full-duplex SPI bus with the DW3000 on its own chip select (SPI mode 0, MSB first).
class SpiBus {
 public:
  // One transaction with chip select held low throughout: clocks out `header` (1 or 2 bytes, see
  // dw3000_regs.h), then `len` data bytes. For a write, `tx` holds them and `rx` may be null; for
  // a read, `tx` may be null (zeros are clocked out) and what the chip returns during the data
  // phase lands in `rx`. A fast command is a 1-byte header with len = 0. Returns non-OK only when
  // the platform could not run the transfer (bus error); the chip itself never reports errors
  // here, so a missing module reads as all ones or all zeros.
  virtual Status Transfer(const uint8_t* header, size_t header_len, const uint8_t* tx, uint8_t* rx,
                          size_t len) = 0;
  // Clock rate: at most ~7 MHz until the PLL has locked (slow = true), up to 38 MHz after.
  virtual void SetSlowClock(bool slow) = 0;

 protected:
  ~SpiBus() = default;
};

// The DW3000's control lines.
class RadioPins {
 public:
  // Drives RSTn: true holds the chip in reset (RSTn low), false releases it (open drain, high).
  virtual void SetReset(bool asserted) = 0;
  // Level of the IRQ line (active high). The platform's ISR should wake the driver's context,
  // which then calls Dw3000Radio::OnIrq().
  virtual bool IrqLevel() const = 0;
  // WAKEUP line, if wired: true drives it high. Returns false when the board has no WAKEUP line
  // (the driver then wakes the chip by holding chip select low with a dummy read).
  virtual bool SetWakeup(bool high) = 0;

 protected:
  ~RadioPins() = default;
};

}  // namespace uwb::drivers::dw3000
