// DW3000 register map: the one place that names the chip's addresses, fields, fast commands and the
// SPI header encoding. Both the driver (firmware/drivers/dw3000) and the register-level model
// (firmware/sim/dw3000_model) use it; no other file holds a DW3000 magic number.
//
// Source: Qorvo "DW3000 User Manual" v1.1 (register map, section 8; SPI transaction format, 2.3.1;
// fast commands, 9; OTP memory map, 7.3; diagnostics, 4.7.1-4.7.2), cross-checked field by field
// against Qorvo's public DW3000 API headers (dw3000_deca_regs.h / dw3000_deca_vals.h, API 06.00.xx).
// Typed here, not copied. Values marked (API) come from the API sources, not the manual's tables.
//
// Addresses: a register is (file, offset, length in bytes). All values are little-endian.
// Pure constants; thread-safe; usable under the MCU rules.
#pragma once

#include <cstdint>

namespace uwb::drivers::dw3000::regs {

struct Reg {
  uint8_t file;    // register file id, 0x00..0x1F
  uint8_t offset;  // byte offset inside the file, 0x00..0x7F
  uint8_t len;     // width in bytes
};

// ---- SPI transaction header (User Manual 2.3.1.2) ----------------------------------------------
// Byte 0: bit 7 = write, bit 6 = full (two-byte) address, bits 5:1 = file id, bit 0 = offset bit 6
// (full address) / 1 for a fast command (short form with bit 6 = 0).
// Byte 1 (full address only): bits 7:2 = offset[5:0], bits 1:0 = mode.
inline constexpr uint8_t kHdrWrite = 0x80;
inline constexpr uint8_t kHdrFullAddress = 0x40;
inline constexpr uint8_t kHdrFileShift = 1;
inline constexpr uint8_t kHdrFileMask = 0x3E;
inline constexpr uint8_t kHdrOffsetBit6 = 0x01;      // byte 0, full address
inline constexpr uint8_t kHdrFastCommandBit = 0x01;  // byte 0, short form
inline constexpr uint8_t kHdrOffsetLowShift = 2;     // byte 1
inline constexpr uint8_t kHdrOffsetLowMask = 0x3F;   // offset bits 5:0 go to byte 1
inline constexpr uint8_t kHdrModeMask = 0x03;        // byte 1
inline constexpr uint8_t kMaxOffset = 0x7F;
inline constexpr uint8_t kMaxFile = 0x1F;
// Byte-1 modes (with the write bit set): masked AND-OR writes. Data = AND mask then OR mask, each
// of the mode's width: the register becomes (old & AND) | OR.
inline constexpr uint8_t kModePlain = 0;
inline constexpr uint8_t kModeAndOr8 = 1;
inline constexpr uint8_t kModeAndOr16 = 2;
inline constexpr uint8_t kModeAndOr32 = 3;

// ---- Fast commands (User Manual 9, Table "fast commands") ---------------------------------------
// Sent as one byte: kHdrWrite | (cmd << kHdrFileShift) | kHdrFastCommandBit.
enum class FastCmd : uint8_t {
  kTxRxOff = 0x00,  // TXRXOFF: abort TX/RX, go to IDLE_PLL
  kTx = 0x01,
  kRx = 0x02,
  kDtx = 0x03,      // delayed TX at DX_TIME
  kDrx = 0x04,
  kTxW4r = 0x0C,    // TX, then RX after ACK_RESP.W4R_TIM
  kDtxW4r = 0x0D,
  kClrIrqs = 0x12,  // clear all SYS_STATUS events
};
constexpr uint8_t FastCommandByte(FastCmd c) {
  return static_cast<uint8_t>(kHdrWrite | (static_cast<uint8_t>(c) << kHdrFileShift) |
                              kHdrFastCommandBit);
}

// ---- File 0x00: general configuration ------------------------------------------------------------
inline constexpr Reg kDevId{0x00, 0x00, 4};
inline constexpr uint32_t kDevIdDw3110 = 0xDECA0302;  // DW3110 (non-PDoA), as on the DWM3000
inline constexpr uint32_t kDevIdDw3120 = 0xDECA0312;  // DW3120 (PDoA)
inline constexpr uint32_t kDevIdRidTagMask = 0xFFFF0000;
inline constexpr uint32_t kDevIdRidTag = 0xDECA0000;
inline constexpr uint32_t kDevIdRevMask = 0x0000000F;

inline constexpr Reg kSysCfg{0x00, 0x10, 4};
inline constexpr uint32_t kSysCfgPhrMode = 1u << 4;   // 1 = DW proprietary long-frame PHR
inline constexpr uint32_t kSysCfgPhr6M8 = 1u << 5;    // PHR at the data rate (6.8 Mb/s)
inline constexpr uint32_t kSysCfgCiaIpatov = 1u << 7; // run the CIA on the Ipatov preamble
inline constexpr uint32_t kSysCfgCiaSts = 1u << 8;    // run the CIA on the STS
inline constexpr uint32_t kSysCfgRxwtoe = 1u << 9;    // frame-wait timeout enable
inline constexpr uint32_t kSysCfgCpSpcShift = 12;     // STS packet configuration (2 bits)
inline constexpr uint32_t kSysCfgCpSpcMask = 0x3u << 12;

inline constexpr Reg kSysTime{0x00, 0x1C, 4};  // device time bits [39:8]; bit 0 reads 0
inline constexpr uint8_t kSysTimeShift = 8;
inline constexpr uint32_t kSysTimeMask = 0xFFFFFFFE;

inline constexpr Reg kTxFctrl{0x00, 0x24, 4};
inline constexpr uint32_t kTxFctrlFlenMask = 0x3FF;          // TXFLEN: PSDU bytes incl. FCS
inline constexpr uint32_t kTxFctrlTxbr = 1u << 10;           // 1 = 6.8 Mb/s, 0 = 850 kb/s
inline constexpr uint32_t kTxFctrlTr = 1u << 11;             // ranging bit in the PHR
inline constexpr uint32_t kTxFctrlTxpsrShift = 12;           // TXPSR: preamble length code
inline constexpr uint32_t kTxFctrlTxpsrMask = 0xFu << 12;
inline constexpr uint32_t kTxFctrlTxbOffsetMask = 0x3FFu << 16;  // TX buffer start offset
inline constexpr Reg kTxFctrlHi{0x00, 0x28, 4};              // FINE_PLEN in bits 15:8 (0 = TXPSR)

inline constexpr Reg kDxTime{0x00, 0x2C, 4};  // delayed TX/RX time bits [39:8]; bit 0 ignored
inline constexpr uint32_t kDxTimeMask = 0xFFFFFFFE;
inline constexpr Reg kRxFwto{0x00, 0x34, 4};  // frame-wait timeout, 20 bits, 1 UUS (512/499.2 MHz) units
inline constexpr uint32_t kRxFwtoMask = 0xFFFFF;

inline constexpr Reg kSysEnable{0x00, 0x3C, 4};  // SYS_ENABLE_LO: same bit layout as SYS_STATUS
inline constexpr Reg kSysEnableHi{0x00, 0x40, 4};  // SYS_ENABLE_HI: same layout as SYS_STATUS_HI
inline constexpr Reg kSysStatus{0x00, 0x44, 4};  // event bits, write 1 to clear
inline constexpr uint32_t kStatusIrqs = 1u << 0;
inline constexpr uint32_t kStatusCpLock = 1u << 1;    // clock PLL locked
inline constexpr uint32_t kStatusSpiCrcE = 1u << 2;
inline constexpr uint32_t kStatusTxFrb = 1u << 4;
inline constexpr uint32_t kStatusTxPrs = 1u << 5;
inline constexpr uint32_t kStatusTxPhs = 1u << 6;
inline constexpr uint32_t kStatusTxFrs = 1u << 7;     // TX frame sent
inline constexpr uint32_t kStatusRxPrd = 1u << 8;     // preamble detected
inline constexpr uint32_t kStatusRxSfdd = 1u << 9;
inline constexpr uint32_t kStatusCiaDone = 1u << 10;
inline constexpr uint32_t kStatusRxPhd = 1u << 11;
inline constexpr uint32_t kStatusRxPhe = 1u << 12;    // PHR error
inline constexpr uint32_t kStatusRxFr = 1u << 13;
inline constexpr uint32_t kStatusRxFcg = 1u << 14;    // RX frame, good FCS
inline constexpr uint32_t kStatusRxFce = 1u << 15;    // FCS error
inline constexpr uint32_t kStatusRxFsl = 1u << 16;    // Reed-Solomon sync loss
inline constexpr uint32_t kStatusRxFto = 1u << 17;    // frame-wait timeout
inline constexpr uint32_t kStatusCiaErr = 1u << 18;
inline constexpr uint32_t kStatusRxOvrr = 1u << 20;
inline constexpr uint32_t kStatusRxPto = 1u << 21;    // preamble-detect timeout
inline constexpr uint32_t kStatusSpiRdy = 1u << 23;   // SPI ready after reset / wake-up
inline constexpr uint32_t kStatusRcInit = 1u << 24;   // reached IDLE_RC
inline constexpr uint32_t kStatusRxSto = 1u << 26;    // SFD timeout
inline constexpr uint32_t kStatusHpdWarn = 1u << 27;  // delayed TX/RX time already passed (late)
inline constexpr uint32_t kStatusCpErr = 1u << 28;    // STS quality error
inline constexpr uint32_t kStatusArfe = 1u << 29;     // frame filter rejection
// Reserved bits (read 0 on a working chip): set means the read is not the chip's (MISO floating).
inline constexpr uint32_t kStatusReservedMask = (1u << 22) | (1u << 30) | (1u << 31);
inline constexpr Reg kSysStatusHi{0x00, 0x48, 4};
inline constexpr uint32_t kStatusHiRxPrej = 1u << 1;  // preamble rejection
// SYS_STATUS and SYS_STATUS_HI read in one transaction (low word = SYS_STATUS).
inline constexpr Reg kSysStatusAll{0x00, 0x44, 8};

// The RX error set the driver turns into kReceiveFailed (User Manual 8.2.2.23).
inline constexpr uint32_t kStatusAllRxErr =
    kStatusRxPhe | kStatusRxFce | kStatusRxFsl | kStatusRxSto | kStatusArfe | kStatusCiaErr |
    kStatusCpErr;
inline constexpr uint32_t kStatusAllRxTo = kStatusRxFto | kStatusRxPto;
inline constexpr uint32_t kStatusAllRxGood =
    kStatusRxPrd | kStatusRxSfdd | kStatusCiaDone | kStatusRxPhd | kStatusRxFr | kStatusRxFcg;
inline constexpr uint32_t kStatusAllTx = kStatusTxFrb | kStatusTxPrs | kStatusTxPhs | kStatusTxFrs;

inline constexpr Reg kRxFinfo{0x00, 0x4C, 4};
inline constexpr uint32_t kRxFinfoFlenMask = 0x3FF;  // RXFLEN: PSDU bytes incl. FCS
inline constexpr uint32_t kRxFinfoRxpaccShift = 20;  // RXPACC: preamble symbols accumulated
inline constexpr uint32_t kRxFinfoRxpaccMask = 0xFFFu << 20;

inline constexpr Reg kRxTime{0x00, 0x64, 5};  // RX_STAMP, 40 bits, RX antenna delay applied
inline constexpr Reg kTxTime{0x00, 0x74, 5};  // TX_STAMP, 40 bits, TX antenna delay applied

// ---- File 0x01 ------------------------------------------------------------------------------------
inline constexpr Reg kTxAntd{0x01, 0x04, 2};   // TX antenna delay, device ticks
inline constexpr Reg kAckResp{0x01, 0x08, 4};  // W4R_TIM bits 19:0: TX-to-RX delay, 1 UUS units
inline constexpr uint32_t kAckRespW4rTimMask = 0xFFFFF;
inline constexpr Reg kTxPower{0x01, 0x0C, 4};  // four 8-bit coarse/fine power settings
inline constexpr Reg kChanCtrl{0x01, 0x14, 2};
inline constexpr uint32_t kChanCtrlRfChan9 = 1u << 0;  // 0 = channel 5, 1 = channel 9
inline constexpr uint32_t kChanCtrlSfdShift = 1;        // SFD_TYPE, 2 bits
inline constexpr uint32_t kChanCtrlSfdMask = 0x3u << 1;
inline constexpr uint32_t kChanCtrlTxPcodeShift = 3;    // TX preamble code, 5 bits
inline constexpr uint32_t kChanCtrlTxPcodeMask = 0x1Fu << 3;
inline constexpr uint32_t kChanCtrlRxPcodeShift = 8;    // RX preamble code, 5 bits
inline constexpr uint32_t kChanCtrlRxPcodeMask = 0x1Fu << 8;
// SFD_TYPE values (User Manual 8.2.3.5)
inline constexpr uint32_t kSfdIeee8 = 0;     // IEEE 802.15.4 short 8-symbol
inline constexpr uint32_t kSfdDecawave8 = 1; // Decawave proprietary 8-symbol
inline constexpr uint32_t kSfdDecawave16 = 2;
inline constexpr uint32_t kSfdIeee4z8 = 3;   // IEEE 802.15.4z 8-symbol

// ---- File 0x02: STS ------------------------------------------------------------------------------
inline constexpr Reg kStsCfg{0x02, 0x00, 2};  // CPS_LEN bits 7:0: STS length / 8 - 1
inline constexpr uint32_t kStsCfgLenMask = 0xFF;
inline constexpr uint32_t kStsLenUnitSymbols = 8;

// ---- File 0x03: digital gain control -------------------------------------------------------------
inline constexpr Reg kDgcDbg{0x03, 0x60, 4};
inline constexpr uint32_t kDgcDecisionShift = 28;  // DGC_DECISION, 3 bits (used in power formulas)
inline constexpr uint32_t kDgcDecisionMask = 0x7u << 28;

// ---- File 0x04: RX calibration (PGF: the receiver's programmable gain filter) -------------------
inline constexpr Reg kRxCalCfg{0x04, 0x0C, 4};
inline constexpr uint32_t kRxCalModeMask = 0x3;        // CAL_MODE bits 1:0
inline constexpr uint32_t kRxCalModeCal = 0x1;         // 1: calibration mode
inline constexpr uint32_t kRxCalEn = 1u << 4;          // CAL_EN: start
inline constexpr uint32_t kRxCalCompDlyShift = 16;     // COMP_DLY bits 19:16
inline constexpr uint32_t kRxCalCompDly = 0x2;         // (API) value used for the PGF calibration
inline constexpr uint32_t kRxCalReadEn = 1u << 16;     // (API) set after calibration to read results
inline constexpr Reg kRxCalResI{0x04, 0x14, 4};
inline constexpr Reg kRxCalResQ{0x04, 0x1C, 4};
inline constexpr uint32_t kRxCalResultFail = 0x1FFFFFFF;  // (API) ERR_RX_CAL_FAIL
inline constexpr Reg kRxCalSts{0x04, 0x20, 1};            // 1 = calibration done (write 1 to clear)
inline constexpr uint32_t kRxCalStsDone = 0x1;

// ---- File 0x06: receiver tuning ------------------------------------------------------------------
inline constexpr Reg kDtune0{0x06, 0x00, 4};
inline constexpr uint32_t kDtune0PacMask = 0x3;  // PRE_PAC_SYM: 0 = PAC8, 1 = 16, 2 = 32, 3 = 4
inline constexpr uint32_t kPac8 = 0, kPac16 = 1, kPac32 = 2, kPac4 = 3;
inline constexpr uint32_t kDtune0SfdTocShift = 16;  // RX_SFD_TOC, symbols
inline constexpr Reg kDtune1PreToc{0x06, 0x04, 2};  // DTUNE1 PRE_TOC: preamble-detect timeout, PACs
inline constexpr uint32_t kPreTocMax = 0xFFFF;       // 0 = no timeout

// ---- File 0x07: RF ------------------------------------------------------------------------------
inline constexpr Reg kTxCtrlLoB2{0x07, 0x1A, 1};  // TX_CTRL_LO byte 2: TX analog trim
inline constexpr uint32_t kTxCtrlLoB2Value = 0x0E;  // (API) RF_TXCTRL_LO_B2
inline constexpr Reg kTxCtrlHi{0x07, 0x1C, 4};  // TX_PG_DELAY bits 5:0 (pulse-generator delay)
inline constexpr uint32_t kTxPgDelayMask = 0x3F;
inline constexpr Reg kLdoCtrl{0x07, 0x48, 2};
inline constexpr uint32_t kLdoVddms1En = 1u << 0;   // LDOs the PGF calibration needs on
inline constexpr uint32_t kLdoVddms3En = 1u << 2;
inline constexpr uint32_t kLdoVddif2En = 1u << 8;
inline constexpr Reg kLdoRloadB1{0x07, 0x51, 1};     // LDO_RLOAD byte 1
inline constexpr uint32_t kLdoRloadB1Value = 0x14;  // (API) LDO_RLOAD_VAL_B1
inline constexpr Reg kLdoTuneLo{0x07, 0x40, 4};
inline constexpr Reg kLdoTuneHi{0x07, 0x44, 4};

// ---- File 0x09: PLL and crystal -----------------------------------------------------------------
inline constexpr Reg kPllCfg{0x09, 0x00, 2};
inline constexpr Reg kPllCal{0x09, 0x08, 4};
inline constexpr uint32_t kPllCalEn = 1u << 8;  // run PLL calibration on the next lock
inline constexpr uint32_t kPllCalLockDelay = 0x81;  // (API) RF_PLL_CFG_LD: byte 0, longer lock delay
inline constexpr uint32_t kPllCalByte0Mask = 0xFF;
inline constexpr Reg kPllStatus{0x09, 0x0C, 4};
inline constexpr uint32_t kPllStatusLock = 1u << 1;
inline constexpr Reg kXtal{0x09, 0x14, 1};
inline constexpr uint32_t kXtalTrimMask = 0x7F;

// ---- File 0x0A: always-on (sleep) ----------------------------------------------------------------
inline constexpr Reg kAonDigCfg{0x0A, 0x00, 2};
inline constexpr uint32_t kOnwakeAonDld = 1u << 0;   // restore the configuration from AON on wake
inline constexpr uint32_t kOnwakeGo2Idle = 1u << 8;  // go to IDLE_PLL (lock the PLL) after wake
inline constexpr Reg kAonCtrl{0x0A, 0x04, 1};
inline constexpr uint32_t kAonArraySave = 1u << 1;   // save the configuration and enter sleep
inline constexpr Reg kAnaCfg{0x0A, 0x14, 1};
inline constexpr uint32_t kAnaSleepEn = 1u << 0;
inline constexpr uint32_t kAnaWakeCsn = 1u << 3;     // wake on chip select held low
inline constexpr uint32_t kAnaWakeWup = 1u << 4;     // wake on the WAKEUP pin

// ---- File 0x0B: OTP ----------------------------------------------------------------------------
inline constexpr Reg kOtpAddr{0x0B, 0x04, 2};
inline constexpr Reg kOtpCfg{0x0B, 0x08, 2};
inline constexpr uint32_t kOtpCfgManEn = 1u << 0;  // manual control
inline constexpr uint32_t kOtpCfgRead = 1u << 1;   // read the word at OTP_ADDR into OTP_RDATA
inline constexpr uint32_t kOtpCfgLdoKick = 1u << 7;
inline constexpr uint32_t kOtpCfgBiasKick = 1u << 8;
inline constexpr Reg kOtpRdata{0x0B, 0x10, 4};
// OTP word addresses (User Manual 7.3, Table "OTP memory map")
inline constexpr uint16_t kOtpLdoTuneLo = 0x04;
inline constexpr uint16_t kOtpLdoTuneHi = 0x05;
inline constexpr uint16_t kOtpPartId = 0x06;
inline constexpr uint16_t kOtpLotIdLo = 0x0D;  // (API: WSLOTID_LOW)
inline constexpr uint16_t kOtpLotIdHi = 0x0E;
inline constexpr uint16_t kOtpBiasTune = 0x0A;  // bias tune in bits 20:16
inline constexpr uint32_t kOtpBiasTuneShift = 16;
inline constexpr uint32_t kOtpBiasTuneMask = 0x1F;
inline constexpr uint16_t kOtpXtalTrim = 0x1E;  // bits 6:0; 0 = not programmed
inline constexpr uint8_t kDefaultXtalTrim = 0x2E;  // (API) mid-range trim for an empty OTP

// ---- File 0x0C: CIA results ------------------------------------------------------------------------
inline constexpr Reg kCiaDiag0{0x0C, 0x20, 4};
inline constexpr uint32_t kCoePpmMask = 0x1FFF;  // COE_PPM: 13-bit signed clock offset, 2^-26 per LSB
inline constexpr uint32_t kCoePpmSignBit = 0x1000;
inline constexpr double kCoePpmLsb = 1e6 / 67108864.0;  // ppm per LSB (2^-26 as a ratio)
inline constexpr Reg kIpDiag1{0x0C, 0x2C, 4};  // IPCHANNELAREA (C), 17 bits
inline constexpr uint32_t kIpChannelAreaMask = 0x1FFFF;
inline constexpr Reg kIpDiag2{0x0C, 0x30, 4};  // first-path amplitude F1, 22 bits, 2 fractional
inline constexpr Reg kIpDiag3{0x0C, 0x34, 4};  // F2
inline constexpr Reg kIpDiag4{0x0C, 0x38, 4};  // F3
inline constexpr uint32_t kIpFpAmpMask = 0x3FFFFF;
inline constexpr Reg kIpDiag12{0x0C, 0x58, 4};  // IPNACC (N): preamble symbols accumulated, 12 bits
inline constexpr uint32_t kIpNaccMask = 0xFFF;

// ---- File 0x0E: CIA configuration ------------------------------------------------------------------
inline constexpr Reg kCiaConf{0x0E, 0x00, 4};  // RXANTD bits 15:0: RX antenna delay, ticks
inline constexpr uint32_t kCiaConfRxAntdMask = 0xFFFF;

// ---- File 0x0F: digital diagnostics -----------------------------------------------------------------
inline constexpr Reg kSysState{0x0F, 0x30, 4};
inline constexpr uint32_t kSysStatePmscShift = 16;  // byte 2: TSE/PMSC state
inline constexpr uint32_t kSysStatePmscMask = 0xFFu << 16;
inline constexpr uint32_t kPmscIdlePll = 0x03;  // (API) IDLE_PLL; smaller values = INIT_RC/IDLE_RC
inline constexpr uint32_t kPmscTx = 0x0D;       // (API) transmitter sequencing
// (API DW_SYS_STATE_TXERR) whole SYS_STATE after a delayed TX whose time came too soon to start
// the preamble: the sequencer is in TX but the transmitter stayed idle.
inline constexpr uint32_t kSysStateTxErr = 0x000D0000;
inline constexpr uint32_t kSysStateTxStateMask = 0xF;  // TX_STATE bits 3:0; 0 = transmitter idle

// ---- File 0x11: PMSC ---------------------------------------------------------------------------
inline constexpr Reg kSeqCtrl{0x11, 0x08, 4};
inline constexpr uint32_t kSeqAinit2Idle = 1u << 8;  // go INIT_RC -> IDLE_PLL automatically
inline constexpr uint32_t kSeqForce2Init = 1u << 23;

// ---- Buffers ------------------------------------------------------------------------------------
inline constexpr uint8_t kRxBuffer0File = 0x12;
inline constexpr uint8_t kTxBufferFile = 0x14;
inline constexpr uint16_t kBufferBytes = 1024;

// ---- PHY encodings (User Manual 8.2.2.5 TX_FCTRL.TXPSR) ---------------------------------------
// TXPSR code for a preamble length in symbols; 0 = unsupported.
constexpr uint32_t TxpsrCode(uint16_t symbols) {
  switch (symbols) {
    case 32: return 0x4;  // (API) DWT_PLEN_32
    case 64: return 0x1;
    case 128: return 0x5;
    case 256: return 0x9;
    case 512: return 0xD;
    case 1024: return 0x2;
    case 1536: return 0x6;
    case 2048: return 0xA;
    case 4096: return 0x3;
    default: return 0;
  }
}
constexpr uint16_t PreambleSymbols(uint32_t txpsr) {
  switch (txpsr) {
    case 0x4: return 32;
    case 0x1: return 64;
    case 0x5: return 128;
    case 0x9: return 256;
    case 0xD: return 512;
    case 0x2: return 1024;
    case 0x6: return 1536;
    case 0xA: return 2048;
    case 0x3: return 4096;
    default: return 0;
  }
}
// PAC size recommended for a preamble length (User Manual 4.1.1 / API dwt_pac_size_e: PAC4 below
// 127 symbols, PAC8 at 128, PAC16 at 256, PAC32 from 512 up).
constexpr uint32_t PacCode(uint16_t preamble_symbols) {
  if (preamble_symbols < 128) return kPac4;
  if (preamble_symbols < 256) return kPac8;
  if (preamble_symbols < 512) return kPac16;
  return kPac32;
}
constexpr uint32_t PacSymbols(uint32_t pac_code) {
  return pac_code == kPac4 ? 4 : pac_code == kPac8 ? 8 : pac_code == kPac16 ? 16 : 32;
}

// Per-channel TX settings of Qorvo's examples (API config_options): PG delay and TX power. The
// whole TX_CTRL_HI word per channel is the API's RF_TXCTRL_CH5 / _CH9 (PG delay in bits 5:0).
inline constexpr uint32_t kPgDelayCh5 = 0x34;
inline constexpr uint32_t kPgDelayCh9 = 0x34;
inline constexpr uint32_t kTxCtrlHiCh5 = 0x1C071100 | kPgDelayCh5;
inline constexpr uint32_t kTxCtrlHiCh9 = 0x1C010000 | kPgDelayCh9;
inline constexpr uint32_t kTxPowerCh5 = 0xFDFDFDFD;
inline constexpr uint32_t kTxPowerCh9 = 0xFEFEFEFE;
// PLL configuration per channel (API RF_PLL_CFG_CH5 / _CH9).
inline constexpr uint32_t kPllCfgCh5 = 0x1F3C;
inline constexpr uint32_t kPllCfgCh9 = 0x0F3C;

// Diagnostics constants (User Manual 4.7.1/4.7.2): received and first-path power
//   rx = 10 log10(C * 2^21 / N^2) - A + 6 * D,  fp = 10 log10((F1^2 + F2^2 + F3^2) / N^2) - A + 6 * D
// with F values divided by 4 (2 fractional bits), D = DGC_DECISION, A per PRF.
inline constexpr double kPowerAPrf64 = 121.7;
inline constexpr double kPowerAPrf16 = 113.8;
inline constexpr double kPowerCScale = 2097152.0;  // 2^21
inline constexpr double kPowerDgcStepDb = 6.0;
inline constexpr double kFpAmpFractionScale = 4.0;

// Time units.
inline constexpr double kUusSeconds = 512.0 / 499.2e6;  // 1 UUS: RX_FWTO, W4R_TIM units
inline constexpr double kPreambleSymbolSecondsPrf16 = 496.0 / 499.2e6;
inline constexpr double kPreambleSymbolSecondsPrf64 = 508.0 / 499.2e6;

}  // namespace uwb::drivers::dw3000::regs
