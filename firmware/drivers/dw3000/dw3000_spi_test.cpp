// Dw3000Spi transaction encoding and the diagnostics arithmetic, against values worked out by hand
// from the User Manual's header format (not from dw3000_regs.h's helpers).
#include "firmware/drivers/dw3000/dw3000_spi.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "firmware/drivers/dw3000/dw3000_diagnostics.h"

namespace uwb::drivers::dw3000 {
namespace {

struct RecordingBus : SpiBus {
  std::vector<std::vector<uint8_t>> headers;
  std::vector<std::vector<uint8_t>> data;
  uint8_t fill = 0x5A;
  Status Transfer(const uint8_t* h, size_t hl, const uint8_t* tx, uint8_t* rx,
                  size_t len) override {
    headers.emplace_back(h, h + hl);
    data.emplace_back(tx != nullptr ? std::vector<uint8_t>(tx, tx + len) : std::vector<uint8_t>{});
    for (size_t i = 0; rx != nullptr && i < len; ++i) rx[i] = static_cast<uint8_t>(fill + i);
    return Status::Ok();
  }
  void SetSlowClock(bool) override {}
};

TEST(Dw3000Spi, ShortReadOfOffsetZero) {
  RecordingBus bus;
  Dw3000Spi spi(bus);
  EXPECT_EQ(spi.Read(regs::kDevId), 0x5D5C5B5Au);  // little-endian
  ASSERT_EQ(bus.headers.size(), 1u);
  EXPECT_EQ(bus.headers[0], (std::vector<uint8_t>{0x00}));
}

TEST(Dw3000Spi, FullAddressWriteAndRead) {
  RecordingBus bus;
  Dw3000Spi spi(bus);
  spi.Write(regs::kTxAntd, 0x4001);  // file 0x01, offset 0x04
  EXPECT_EQ(bus.headers[0], (std::vector<uint8_t>{0xC2, 0x10}));
  EXPECT_EQ(bus.data[0], (std::vector<uint8_t>{0x01, 0x40}));
  (void)spi.Read(regs::kIpDiag12);  // file 0x0C, offset 0x58: offset bit 6 goes in byte 0
  EXPECT_EQ(bus.headers[1], (std::vector<uint8_t>{0x59, 0x60}));
  spi.Write(regs::kTxBufferFile, 0, bus.data[0].data(), 2);  // offset 0: short write
  EXPECT_EQ(bus.headers[2], (std::vector<uint8_t>{0xA8}));
}

TEST(Dw3000Spi, MaskedWritesCarryAndThenOr) {
  RecordingBus bus;
  Dw3000Spi spi(bus);
  spi.AndOr(regs::kSysCfg, 0xFFFFFFDFu, 0x00000080u);  // 32-bit: mode 3
  EXPECT_EQ(bus.headers[0], (std::vector<uint8_t>{0xC0, 0x43}));
  EXPECT_EQ(bus.data[0], (std::vector<uint8_t>{0xDF, 0xFF, 0xFF, 0xFF, 0x80, 0, 0, 0}));
  spi.AndOr(regs::kChanCtrl, 0xFFFE, 0x0001);  // 16-bit: mode 2, file 1 offset 0x14
  EXPECT_EQ(bus.headers[1], (std::vector<uint8_t>{0xC2, 0x52}));
  EXPECT_EQ(bus.data[1], (std::vector<uint8_t>{0xFE, 0xFF, 0x01, 0x00}));
  spi.AndOr(regs::kXtal, 0x80, 0x23);  // 8-bit: mode 1, file 9 offset 0x14
  EXPECT_EQ(bus.headers[2], (std::vector<uint8_t>{0xD2, 0x51}));
  EXPECT_EQ(bus.data[2], (std::vector<uint8_t>{0x80, 0x23}));
}

TEST(Dw3000Spi, FastCommandsAreOneByte) {
  RecordingBus bus;
  Dw3000Spi spi(bus);
  // Values from the User Manual's fast-command table.
  spi.FastCommand(regs::FastCmd::kTxRxOff);
  spi.FastCommand(regs::FastCmd::kTx);
  spi.FastCommand(regs::FastCmd::kRx);
  spi.FastCommand(regs::FastCmd::kDtx);
  spi.FastCommand(regs::FastCmd::kTxW4r);
  spi.FastCommand(regs::FastCmd::kDtxW4r);
  spi.FastCommand(regs::FastCmd::kClrIrqs);
  const std::vector<uint8_t> want = {0x81, 0x83, 0x85, 0x87, 0x99, 0x9B, 0xA5};
  ASSERT_EQ(bus.headers.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(bus.headers[i], (std::vector<uint8_t>{want[i]})) << i;
    EXPECT_TRUE(bus.data[i].empty());
  }
}

TEST(Dw3000Diagnostics, PowerFormulas) {
  CiaReadings r;
  r.accumulated = 128;
  r.channel_area = 1000;
  // 10 log10(1000 * 2^21 / 128^2) - 121.7 = 10 log10(128000) - 121.7
  EXPECT_NEAR(RxPowerDbm(r, hal::Prf::k64MHz), 10 * std::log10(128000.0) - 121.7, 1e-4);
  EXPECT_NEAR(RxPowerDbm(r, hal::Prf::k16MHz), 10 * std::log10(128000.0) - 113.8, 1e-4);
  r.dgc_decision = 2;
  EXPECT_NEAR(RxPowerDbm(r, hal::Prf::k64MHz), 10 * std::log10(128000.0) - 121.7 + 12, 1e-4);
  r.dgc_decision = 0;
  r.f1 = r.f2 = r.f3 = 4 * 1000;  // F = 1000 after the 2 fractional bits
  EXPECT_NEAR(FirstPathPowerDbm(r, hal::Prf::k64MHz),
              10 * std::log10(3e6 / (128.0 * 128.0)) - 121.7, 1e-4);
  r.accumulated = 0;
  EXPECT_TRUE(std::isnan(RxPowerDbm(r, hal::Prf::k64MHz)));
}

TEST(Dw3000Diagnostics, ClockOffsetIsSigned13Bit) {
  EXPECT_FLOAT_EQ(ClockOffsetPpm(0), 0.0f);
  EXPECT_NEAR(ClockOffsetPpm(671), 671 * 1e6 / 67108864.0, 1e-6);  // +10 ppm
  EXPECT_NEAR(ClockOffsetPpm(0x2000 - 671), -671 * 1e6 / 67108864.0, 1e-6);
  EXPECT_NEAR(ClockOffsetPpm(0x1000), -4096 * 1e6 / 67108864.0, 1e-6);
}

}  // namespace
}  // namespace uwb::drivers::dw3000
