// Dw3000Radio bring-up, OTP, PLL lock, sleep and wake-up (see dw3000_radio.h).
#include <cstdarg>
#include <cstdio>

#include "firmware/drivers/dw3000/dw3000_radio.h"

#if UWB_STATUS_OWNED_MESSAGES
#include <string>
#endif

namespace uwb::drivers::dw3000 {
namespace {

Status Formatted(char* buf, StatusCode code, const char* fmt, va_list args) {
  std::vsnprintf(buf, kStatusMessageBytes, fmt, args);
#if UWB_STATUS_OWNED_MESSAGES
  return Status(code, std::string(buf));
#else
  return Status(code, buf);
#endif
}

const char* SpiHint(uint32_t v) {
  if (v == 0xFFFFFFFFu) return " (SPI reads all ones: module unplugged or MISO floating?)";
  if (v == 0) return " (SPI reads all zeros: no power, chip held in reset or MISO stuck low?)";
  return "";
}

}  // namespace

Status Dw3000Radio::Fail(StatusCode code, const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  Status s = Formatted(message_, code, fmt, args);
  va_end(args);
  return s;
}

Status Dw3000Radio::FailInto(char* buf, StatusCode code, const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  Status s = Formatted(buf, code, fmt, args);
  va_end(args);
  return s;
}

Dw3000Radio::Dw3000Radio(SpiBus& spi, RadioPins& pins, const Dw3000Options& options)
    : spi_(spi),
      pins_(pins),
      options_(options),
      tx_antd_(options.tx_antenna_delay),
      rx_antd_(options.rx_antenna_delay) {}

Status Dw3000Radio::PollStatus(uint32_t mask, const char* step) {
  uint32_t st = 0;
  for (uint32_t i = 0; i < options_.max_polls; ++i) {
    st = static_cast<uint32_t>(spi_.Read(regs::kSysStatus));
    if ((st & mask) == mask) return Status::Ok();
  }
  const uint32_t dev = static_cast<uint32_t>(spi_.Read(regs::kDevId));
  return Fail(StatusCode::kUnavailable,
              "%s not reached after %u polls (SYS_STATUS 0x%08X, DEV_ID 0x%08X)%s", step,
              static_cast<unsigned>(options_.max_polls), static_cast<unsigned>(st),
              static_cast<unsigned>(dev), SpiHint(st));
}

Status Dw3000Radio::Init() {
  ready_ = false;
  asleep_ = false;
  tx_pending_ = false;
  health_ = Status::Ok();
  spi_.ClearBusStatus();
  has_wakeup_ = pins_.SetWakeup(false);
  const Status s = BringUp();
  if (!s.ok()) return s;
  if (!spi_.bus_status().ok()) return spi_.bus_status();
  ready_ = true;
  return Status::Ok();
}

Status Dw3000Radio::BringUp() {
  // 1. Reset; the chip boots to INIT_RC then IDLE_RC (RCINIT and SPIRDY set).
  spi_.bus().SetSlowClock(true);
  pins_.SetReset(true);
  pins_.SetReset(false);
  Status s = PollStatus(regs::kStatusRcInit | regs::kStatusSpiRdy, "bring-up: IDLE_RC");
  if (!s.ok()) return s;
  // 2. Identify the part.
  const uint32_t dev = static_cast<uint32_t>(spi_.Read(regs::kDevId));
  otp_.dev_id = dev;
  if ((dev & ~regs::kDevIdRevMask) != (regs::kDevIdDw3110 & ~regs::kDevIdRevMask) &&
      (dev & ~regs::kDevIdRevMask) != (regs::kDevIdDw3120 & ~regs::kDevIdRevMask)) {
    return Fail(StatusCode::kNotFound, "bring-up: DEV_ID read 0x%08X, want 0x%08X or 0x%08X%s",
                static_cast<unsigned>(dev), static_cast<unsigned>(regs::kDevIdDw3110),
                static_cast<unsigned>(regs::kDevIdDw3120),
                SpiHint(dev)[0] != '\0' ? SpiHint(dev) : " (not a DW3000)");
  }
  ClearStatus(regs::kStatusRcInit | regs::kStatusSpiRdy);
  // 3. OTP calibration.
  s = ReadOtp();
  if (!s.ok()) return s;
  // 4. PHY, PLL, antenna delays, interrupt mask. The DW3000 needs no microcode load (its CIA runs
  // from ROM, unlike the DW1000's LDE).
  ApplyPhy(phy_);
  s = LockPll();
  if (!s.ok()) return s;
  s = CalibratePgf("bring-up");
  if (!s.ok()) return s;
  SetAntennaDelays(tx_antd_, rx_antd_);
  spi_.Write(regs::kSysEnable, regs::kStatusTxFrs | regs::kStatusRxFcg | regs::kStatusAllRxErr |
                                   regs::kStatusAllRxTo);
  spi_.Write(regs::kSysEnableHi, regs::kStatusHiRxPrej);
  spi_.FastCommand(regs::FastCmd::kClrIrqs);
  return Status::Ok();
}

uint32_t Dw3000Radio::OtpRead(uint16_t address) {
  spi_.Write(regs::kOtpAddr, address);
  spi_.Write(regs::kOtpCfg, regs::kOtpCfgManEn | regs::kOtpCfgRead);
  const uint32_t v = static_cast<uint32_t>(spi_.Read(regs::kOtpRdata));
  spi_.Write(regs::kOtpCfg, 0);
  return v;
}

Status Dw3000Radio::ReadOtp() {
  otp_.ldo_tune_lo = OtpRead(regs::kOtpLdoTuneLo);
  otp_.ldo_tune_hi = OtpRead(regs::kOtpLdoTuneHi);
  otp_.bias_tune = static_cast<uint8_t>((OtpRead(regs::kOtpBiasTune) >> regs::kOtpBiasTuneShift) &
                                        regs::kOtpBiasTuneMask);
  otp_.part_id = OtpRead(regs::kOtpPartId);
  otp_.lot_id =
      (static_cast<uint64_t>(OtpRead(regs::kOtpLotIdHi)) << 32) | OtpRead(regs::kOtpLotIdLo);
  const uint32_t xtal = OtpRead(regs::kOtpXtalTrim);
  if (xtal == 0xFFFFFFFFu) {
    return Fail(StatusCode::kDataLoss, "bring-up: XTAL trim OTP read 0x%08X (OTP read failed)",
                static_cast<unsigned>(xtal));
  }
  otp_.xtal_trim_from_otp = (xtal & regs::kXtalTrimMask) != 0;
  otp_.xtal_trim = otp_.xtal_trim_from_otp ? static_cast<uint8_t>(xtal & regs::kXtalTrimMask)
                                           : regs::kDefaultXtalTrim;
  spi_.Write(regs::kXtal, otp_.xtal_trim);
  // Load the LDO and bias tuning from OTP into the analog blocks if the part was calibrated.
  uint32_t kick = 0;
  if (otp_.ldo_tune_lo != 0 && otp_.ldo_tune_hi != 0) kick |= regs::kOtpCfgLdoKick;
  if (otp_.bias_tune != 0) kick |= regs::kOtpCfgBiasKick;
  if (kick != 0) spi_.Write(regs::kOtpCfg, kick);
  return Status::Ok();
}

Status Dw3000Radio::LockPll() {
  spi_.AndOr(regs::kPllCal, ~regs::kPllCalByte0Mask, regs::kPllCalLockDelay);
  spi_.Or(regs::kSeqCtrl, regs::kSeqAinit2Idle);
  spi_.Or(regs::kPllCal, regs::kPllCalEn);
  uint32_t st = 0;
  for (uint32_t i = 0; i < options_.max_polls; ++i) {
    st = static_cast<uint32_t>(spi_.Read(regs::kSysStatus));
    if ((st & regs::kStatusCpLock) != 0) {
      ClearStatus(regs::kStatusCpLock);
      spi_.bus().SetSlowClock(false);
      return Status::Ok();
    }
  }
  const uint32_t pll = static_cast<uint32_t>(spi_.Read(regs::kPllStatus));
  return Fail(StatusCode::kUnavailable,
              "bring-up: PLL did not lock (CPLOCK clear after %u polls, SYS_STATUS 0x%08X, "
              "PLL_STATUS 0x%08X)",
              static_cast<unsigned>(options_.max_polls), static_cast<unsigned>(st),
              static_cast<unsigned>(pll));
}

Status Dw3000Radio::CalibratePgf(const char* step) {
  // The calibration needs the receiver's LDOs on; restore them after.
  const uint32_t ldo = static_cast<uint32_t>(spi_.Read(regs::kLdoCtrl));
  spi_.Or(regs::kLdoCtrl, regs::kLdoVddms1En | regs::kLdoVddms3En | regs::kLdoVddif2En);
  spi_.Write(regs::kRxCalCfg,
             (regs::kRxCalCompDly << regs::kRxCalCompDlyShift) | regs::kRxCalModeCal);
  spi_.Or(regs::kRxCalCfg, regs::kRxCalEn);
  uint32_t sts = 0;
  bool done = false;
  for (uint32_t i = 0; i < options_.max_polls && !done; ++i) {
    sts = static_cast<uint32_t>(spi_.Read(regs::kRxCalSts));
    done = sts == regs::kRxCalStsDone;
  }
  spi_.AndOr(regs::kRxCalCfg, ~(regs::kRxCalModeMask | regs::kRxCalEn), 0);  // normal mode
  spi_.Write(regs::kRxCalSts, regs::kRxCalStsDone);
  spi_.Or(regs::kRxCalCfg, regs::kRxCalReadEn);
  const uint32_t res_i = static_cast<uint32_t>(spi_.Read(regs::kRxCalResI));
  const uint32_t res_q = static_cast<uint32_t>(spi_.Read(regs::kRxCalResQ));
  spi_.Write(regs::kLdoCtrl, ldo);
  if (!done) {
    return Fail(StatusCode::kUnavailable,
                "%s: RX PGF calibration not done after %u polls (RX_CAL_STS 0x%02X)", step,
                static_cast<unsigned>(options_.max_polls), static_cast<unsigned>(sts));
  }
  if (res_i == regs::kRxCalResultFail || res_q == regs::kRxCalResultFail) {
    return Fail(StatusCode::kUnavailable,
                "%s: RX PGF calibration failed (RX_CAL_RESI 0x%08X, RX_CAL_RESQ 0x%08X)", step,
                static_cast<unsigned>(res_i), static_cast<unsigned>(res_q));
  }
  return Status::Ok();
}

Status Dw3000Radio::Sleep() {
  if (!ready_ || asleep_) return Status(StatusCode::kFailedPrecondition, "sleep: radio not up");
  Idle();
  spi_.Write(regs::kAonDigCfg, regs::kOnwakeAonDld | regs::kOnwakeGo2Idle);
  spi_.Write(regs::kAnaCfg,
             regs::kAnaSleepEn | (has_wakeup_ ? regs::kAnaWakeWup : regs::kAnaWakeCsn));
  spi_.Write(regs::kAonCtrl, 0);
  spi_.Write(regs::kAonCtrl, regs::kAonArraySave);
  asleep_ = true;
  return Status::Ok();
}

Status Dw3000Radio::Wake() {
  if (!asleep_) return Status(StatusCode::kFailedPrecondition, "wake-up: radio not asleep");
  spi_.bus().SetSlowClock(true);
  if (has_wakeup_) {
    pins_.SetWakeup(true);
  } else {
    // Chip select held low for the length of one read wakes the chip (no WAKEUP line).
    spi_.Read(regs::kRxBuffer0File, 0, rx_buf_.data(), rx_buf_.size());
  }
  Status s = PollStatus(regs::kStatusRcInit | regs::kStatusSpiRdy, "wake-up: IDLE_RC");
  if (has_wakeup_) pins_.SetWakeup(false);
  if (!s.ok()) return s;
  const uint32_t dev = static_cast<uint32_t>(spi_.Read(regs::kDevId));
  if (dev != otp_.dev_id) {
    return Fail(StatusCode::kUnavailable, "wake-up: DEV_ID read 0x%08X, was 0x%08X%s",
                static_cast<unsigned>(dev), static_cast<unsigned>(otp_.dev_id), SpiHint(dev));
  }
  ClearStatus(regs::kStatusRcInit | regs::kStatusSpiRdy);
  // The AON array restores the configuration; rewrite it if it did not survive.
  const uint32_t want_chan = static_cast<uint32_t>(
      (phy_.channel == 9 ? regs::kChanCtrlRfChan9 : 0) |
      (static_cast<uint32_t>(phy_.preamble_code) << regs::kChanCtrlTxPcodeShift));
  const uint32_t chan = static_cast<uint32_t>(spi_.Read(regs::kChanCtrl));
  const uint32_t check_mask = regs::kChanCtrlRfChan9 | regs::kChanCtrlTxPcodeMask;
  if ((chan & check_mask) != want_chan) {
    spi_.Write(regs::kXtal, otp_.xtal_trim);
    ApplyPhy(phy_);
    spi_.Write(regs::kSysEnable, regs::kStatusTxFrs | regs::kStatusRxFcg | regs::kStatusAllRxErr |
                                     regs::kStatusAllRxTo);
    spi_.Write(regs::kSysEnableHi, regs::kStatusHiRxPrej);
  }
  s = LockPll();
  if (!s.ok()) return s;
  s = CalibratePgf("wake-up");
  if (!s.ok()) return s;
  asleep_ = false;
  SetAntennaDelays(tx_antd_, rx_antd_);  // cheap, and covers a change made while asleep
  spi_.FastCommand(regs::FastCmd::kClrIrqs);
  return Status::Ok();
}

}  // namespace uwb::drivers::dw3000
