#include "firmware/drivers/dw3000/dw3000_spi.h"

#include <cstring>

namespace uwb::drivers::dw3000 {

size_t Dw3000Spi::Header(uint8_t file, uint16_t offset, bool write, uint8_t mode,
                         uint8_t* hdr) const {
  const uint8_t w = write ? regs::kHdrWrite : 0;
  const uint8_t f = static_cast<uint8_t>((file & regs::kMaxFile) << regs::kHdrFileShift);
  if (offset == 0 && mode == regs::kModePlain) {
    hdr[0] = static_cast<uint8_t>(w | f);
    return 1;
  }
  const uint8_t off = static_cast<uint8_t>(offset & regs::kMaxOffset);
  hdr[0] =
      static_cast<uint8_t>(w | regs::kHdrFullAddress | f | ((off >> 6) & regs::kHdrOffsetBit6));
  hdr[1] = static_cast<uint8_t>(((off & regs::kHdrOffsetLowMask) << regs::kHdrOffsetLowShift) |
                                (mode & regs::kHdrModeMask));
  return 2;
}

void Dw3000Spi::Run(const uint8_t* hdr, size_t hlen, const uint8_t* tx, uint8_t* rx, size_t len) {
  const Status s = bus_.Transfer(hdr, hlen, tx, rx, len);
  if (!s.ok() && bus_status_.ok()) bus_status_ = s;
  if (!s.ok() && rx != nullptr) std::memset(rx, 0, len);
}

void Dw3000Spi::Read(uint8_t file, uint16_t offset, uint8_t* out, size_t len) {
  uint8_t hdr[2];
  const size_t h = Header(file, offset, false, regs::kModePlain, hdr);
  Run(hdr, h, nullptr, out, len);
}

void Dw3000Spi::Write(uint8_t file, uint16_t offset, const uint8_t* data, size_t len) {
  uint8_t hdr[2];
  const size_t h = Header(file, offset, true, regs::kModePlain, hdr);
  Run(hdr, h, data, nullptr, len);
}

uint64_t Dw3000Spi::Read(const regs::Reg& r) {
  uint8_t b[8] = {};
  Read(r.file, r.offset, b, r.len);
  uint64_t v = 0;
  for (size_t i = r.len; i-- > 0;) v = (v << 8) | b[i];
  return v;
}

void Dw3000Spi::Write(const regs::Reg& r, uint64_t value) {
  uint8_t b[8];
  for (size_t i = 0; i < r.len; ++i) b[i] = static_cast<uint8_t>(value >> (8 * i));
  Write(r.file, r.offset, b, r.len);
}

void Dw3000Spi::AndOr(const regs::Reg& r, uint32_t and_mask, uint32_t or_mask) {
  const uint8_t width = r.len >= 4 ? 4 : r.len >= 2 ? 2 : 1;
  const uint8_t mode = width == 4   ? regs::kModeAndOr32
                       : width == 2 ? regs::kModeAndOr16
                                    : regs::kModeAndOr8;
  uint8_t hdr[2];
  const size_t h = Header(r.file, r.offset, true, mode, hdr);
  uint8_t b[8];
  for (size_t i = 0; i < width; ++i) {
    b[i] = static_cast<uint8_t>(and_mask >> (8 * i));
    b[width + i] = static_cast<uint8_t>(or_mask >> (8 * i));
  }
  Run(hdr, h, b, nullptr, 2u * width);
}

void Dw3000Spi::FastCommand(regs::FastCmd cmd) {
  const uint8_t hdr = regs::FastCommandByte(cmd);
  Run(&hdr, 1, nullptr, nullptr, 0);
}

}  // namespace uwb::drivers::dw3000
