// hal::Radio: what the firmware needs from a DW3000-class UWB radio.
//
// Model (Crazyflie Loco-deck style): the radio layer knows no protocol. It turns the chip's
// interrupts into five events and hands each one to the RadioEventSink registered with
// SetEventSink(); the firmware's state machine reacts, calls back into the radio and returns.
//
// Time: every device time is a 40-bit DW3000 timestamp in ticks of 15.65 ps (see
// core/time/device_time.h) of THIS board's free-running clock; differences are modulo 2^40.
// Timestamps mark the RMARKER (end of the SFD) and have the configured antenna delays applied
// exactly like the DW3000: TX timestamp = digital RMARKER time + TX antenna delay, RX timestamp =
// digital RMARKER time - RX antenna delay.
//
// Threading: not thread-safe. All calls and all events happen on one execution context (the
// firmware's event loop; in the simulator, the simulation thread). Events are delivered from that
// context, never concurrently with another call; a sink may call any Radio method from OnRadioEvent.
// Memory: implementations allocate nothing after construction; no call blocks.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"

namespace uwb::hal {

// What the radio tells the firmware. Exactly the Loco-deck set.
enum class RadioEvent : uint8_t {
  kPacketReceived,  // a frame with a good FCS is in the RX buffer; RX timestamp/diagnostics valid
  kPacketSent,      // the frame requested by Transmit() has left; TxTimestamp() is valid
  kTimeout,         // the platform timer (hal::Clock::SetTimer) expired; never raised by the radio
  kReceiveTimeout,  // RX was enabled with a timeout and no preamble was detected before it expired
  kReceiveFailed,   // a preamble was detected but the frame was lost (PHR/FCS error, collision)
};

// Called for every event. Implemented by the firmware's dispatcher.
class RadioEventSink {
 public:
  virtual void OnRadioEvent(RadioEvent event) = 0;

 protected:
  ~RadioEventSink() = default;
};

enum class Prf : uint8_t { k16MHz, k64MHz };
// DW3000 SFD types. Nsfd = 8 symbols for all but kDecawave16 (16 symbols).
enum class SfdType : uint8_t { kIeee8, kDecawave8, kDecawave16, kIeee4z8 };
enum class DataRate : uint8_t { k850kbps, k6M8bps };
// kStandard: PHR at 850 kb/s whatever the data rate; kDataRate: PHR at the data rate (6.8 Mb/s).
enum class PhrRate : uint8_t { kStandard, kDataRate };

// PHY configuration. Two radios exchange frames only with the same channel and preamble code;
// every other field must match too or the frame fails to decode. Defaults = the Qorvo examples.
struct PhyConfig {
  uint8_t channel = 5;                // 5 (6489.6 MHz) or 9 (7987.2 MHz)
  Prf prf = Prf::k64MHz;
  uint16_t preamble_length = 128;     // symbols: 32, 64, 128, 256, 512, 1024, 1536, 2048 or 4096
  uint8_t preamble_code = 9;          // 1..8 at PRF16, 9..24 at PRF64 (9..12 standard)
  SfdType sfd = SfdType::kDecawave8;
  DataRate data_rate = DataRate::k6M8bps;
  PhrRate phr_rate = PhrRate::kStandard;
  uint16_t sts_length = 0;            // STS symbols: 0 = STS off, else 32..2048 (multiple of 8)

  friend bool operator==(const PhyConfig&, const PhyConfig&) = default;
};

// Largest PSDU the DW3000 handles with the standard PHR (including the 2-byte FCS).
inline constexpr size_t kMaxPsduBytes = 127;
// The radio appends the 2-byte FCS: the payload a caller passes is at most this.
inline constexpr size_t kMaxFramePayloadBytes = kMaxPsduBytes - 2;

// How Transmit() sends a frame.
struct TxRequest {
  // false: start now. true: delayed TX; the DW3000 drops the low 9 bits of tx_time_ticks, so the
  // digital RMARKER leaves at DelayedTxTime(tx_time_ticks) and TxTimestamp() reports that plus the
  // TX antenna delay. A time in the past (or more than 2^39 ticks ahead) fails with
  // kFailedPrecondition and nothing is sent (the DW3000's "late" warning).
  bool delayed = false;
  uint64_t tx_time_ticks = 0;  // 40-bit device time of the RMARKER, used when delayed
  // Receive after transmit (DW3000 TX_W4R): enable RX rx_after_tx_delay_us after the frame has
  // left, with rx_timeout_us (0 = wait forever). kPacketSent is still delivered first.
  bool rx_after_tx = false;
  uint32_t rx_after_tx_delay_us = 0;
  uint32_t rx_timeout_us = 0;
};

// Diagnostics of the last good frame (DW3000 CIA_DIAG and carrier integrator).
struct RxDiagnostics {
  float rx_dbm = 0;  // estimated received power, dBm
  float fp_dbm = 0;  // estimated first-path power, dBm; rx_dbm - fp_dbm < 6 dB suggests LOS,
                     // > 10 dB NLOS
  // Clock offset of the SENDER relative to us, ppm, with the DW3000 sign (dwt_readclockoffset):
  // positive when the sender's crystal runs faster than ours. An interval D measured by the sender
  // in its ticks is D * (1 - clock_offset_ppm * 1e-6) of our ticks (so SS-TWR:
  // ToF = (Ra - Db * (1 - c)) / 2). Resolution 2^-26 (0.0149 ppm).
  float clock_offset_ppm = 0;
};

class Radio {
 public:
  virtual ~Radio() = default;

  // Sink of every event; may be null (events are dropped). The sink must outlive the radio or be
  // cleared first. Not owned.
  virtual void SetEventSink(RadioEventSink* sink) = 0;

  // Applies a PHY configuration. kInvalidArgument for an unsupported combination (the old one
  // stays). Turns the transceiver off.
  virtual Status Configure(const PhyConfig& phy) = 0;
  virtual const PhyConfig& phy() const = 0;

  // Antenna delays in device ticks (DW3000 TX_ANTD and CIA_CONF RX delay; nominal 16385 each).
  virtual void SetAntennaDelays(uint16_t tx_ticks, uint16_t rx_ticks) = 0;

  // Current 40-bit device time (SYS_TIME).
  virtual uint64_t DeviceTime() const = 0;

  // Sends `payload` (the FCS is appended by the radio, PSDU = len + 2 bytes). Aborts any RX in
  // progress. Fails with kInvalidArgument if len > kMaxFramePayloadBytes, kFailedPrecondition
  // for a late delayed TX or while a transmission is pending or on the air; on failure nothing is
  // sent and no event follows. The bytes are copied.
  virtual Status Transmit(const uint8_t* payload, size_t len, const TxRequest& request) = 0;

  // Enables the receiver now. timeout_us = 0: listen until a frame, Idle() or Transmit().
  // Otherwise kReceiveTimeout if no preamble is detected within timeout_us of our clock; a frame
  // whose preamble was detected in time is received to its end. After any RX event the receiver
  // is off (no auto re-enable). kFailedPrecondition while a transmission is pending or on the air.
  // Calling it while already receiving restarts reception (and the timeout) now.
  virtual Status StartReceive(uint32_t timeout_us) = 0;

  // Turns the transceiver off (DW3000 TRXOFF): aborts RX and a pending delayed TX. No event.
  virtual void Idle() = 0;

  // Copies the last received frame's payload (without FCS) into `out`; returns its length, or 0
  // if none or if `capacity` is too small (nothing copied then).
  virtual size_t ReadRxFrame(uint8_t* out, size_t capacity) const = 0;
  // RX timestamp of the last good frame, 40-bit ticks, RX antenna delay applied.
  virtual uint64_t RxTimestamp() const = 0;
  // TX timestamp of the last sent frame, 40-bit ticks, TX antenna delay applied.
  virtual uint64_t TxTimestamp() const = 0;
  virtual RxDiagnostics ReadRxDiagnostics() const = 0;
};

}  // namespace uwb::hal
