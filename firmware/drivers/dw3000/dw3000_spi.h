// Dw3000Spi: register access over SpiBus in the DW3000 transaction format (dw3000_regs.h): short
// and full address headers, reads, writes, masked AND-OR writes and fast commands. One job: the
// encoding. Values are little-endian on the wire; widths follow regs::Reg::len.
//
// Errors: a failed transfer is remembered (bus_status()) and reads then return 0. Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"
#include "firmware/drivers/dw3000/dw3000_regs.h"
#include "firmware/drivers/dw3000/spi_bus.h"

namespace uwb::drivers::dw3000 {

class Dw3000Spi {
 public:
  explicit Dw3000Spi(SpiBus& bus) : bus_(bus) {}

  // Raw access to `len` bytes at (file, offset).
  void Read(uint8_t file, uint16_t offset, uint8_t* out, size_t len);
  void Write(uint8_t file, uint16_t offset, const uint8_t* data, size_t len);

  // Register-width access (1..5 bytes; 40-bit timestamps fit).
  uint64_t Read(const regs::Reg& r);
  void Write(const regs::Reg& r, uint64_t value);
  // (reg & and_mask) | or_mask in the chip, one transaction; width 1, 2 or 4 bytes.
  void AndOr(const regs::Reg& r, uint32_t and_mask, uint32_t or_mask);
  void Or(const regs::Reg& r, uint32_t bits) { AndOr(r, ~uint32_t{0}, bits); }
  void FastCommand(regs::FastCmd cmd);

  // OK, or the first bus error since the last ClearBusStatus().
  const Status& bus_status() const { return bus_status_; }
  void ClearBusStatus() { bus_status_ = Status::Ok(); }
  SpiBus& bus() { return bus_; }

 private:
  // Header for (file, offset): short form when offset == 0 and mode is plain, else full address.
  size_t Header(uint8_t file, uint16_t offset, bool write, uint8_t mode, uint8_t* hdr) const;
  void Run(const uint8_t* hdr, size_t hlen, const uint8_t* tx, uint8_t* rx, size_t len);

  SpiBus& bus_;
  Status bus_status_;
};

}  // namespace uwb::drivers::dw3000
