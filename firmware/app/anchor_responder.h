// AnchorResponder: the TWR responder state machine (Crazyflie lpsTwrTag style: OnEvent(event) -> timeout).
//
// The anchor listens all the time. It answers
//   * a unicast poll addressed to it (SS-TWR and DS-TWR) first_reply_us after the poll, and
//   * a broadcast one-to-many poll that names it in slot i, first_reply_us + i * slot_spacing_us
//     after the poll,
// with a DELAYED TX whose ACTUAL timestamp (requested time with the low 9 bits dropped, plus the TX
// antenna delay the radio adds: core DelayedTxTimestamp) it writes into the response. A final of a
// one-to-many round is remembered per tag and its RX timestamp is piggybacked on that tag's next
// response; a final that asks for a report (DS-TWR) is answered at once with a kReport.
// Frames of other PANs, for other addresses, undecodable frames, finals of unknown rounds are counted
// and ignored; the receiver is re-enabled after every event, so the anchor never hangs.
//
// Memory: fixed table of kAnchorTrackedTags tags (least recently polled one is replaced).
// Threading: one execution context (the radio's). Ownership: the radio is borrowed.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/common/status.h"
#include "firmware/app/twr_frames.h"
#include "firmware/hal/radio.h"

namespace uwb {

inline constexpr uint32_t kNoTimeout = 0xFFFFFFFFu;
inline constexpr size_t kAnchorTrackedTags = 64;

struct AnchorCounters {
  uint32_t polls_answered = 0;
  uint32_t finals = 0;
  uint32_t reports_sent = 0;
  uint32_t ignored_frames = 0;     // decoded, but not for us (address, PAN, function)
  uint32_t bad_frames = 0;         // failed strict decoding
  uint32_t late_tx = 0;            // delayed response refused as late
  uint32_t unknown_finals = 0;     // final of a round we did not answer
  uint32_t rx_errors = 0;          // kReceiveFailed
  uint32_t tx_frames = 0;
  uint32_t rx_frames = 0;
};

class AnchorResponder {
 public:
  struct Settings {
    uint16_t address = 0;
    uint16_t pan = 0xDECA;
    uint16_t tx_antenna_delay_ticks = 16385;  // what the radio's TX_ANTD register holds
  };

  explicit AnchorResponder(hal::Radio* radio) : radio_(radio) {}

  // Applies settings (between events) and (re)starts listening. Returns the next timeout, us.
  uint32_t Start(const Settings& settings);
  // Stops: the radio goes idle and events are ignored until Start() or Resume().
  void Stop();
  // Listens again after Stop() with the same settings and the tag table kept (an anchor that lent
  // its radio to a calibration slot, anchor_calibration.h).
  void Resume();
  // Handles one radio or timer event; returns the next timeout in us (kNoTimeout: none).
  uint32_t OnEvent(hal::RadioEvent event);

  const AnchorCounters& counters() const { return counters_; }
  const Settings& settings() const { return settings_; }

 private:
  struct TagEntry {
    uint16_t tag = 0;
    bool used = false;
    uint8_t round = 0;
    uint64_t final_rx = 0;
    bool final_valid = false;
    uint32_t last_use = 0;
  };
  void Listen();
  void HandleFrame();
  void HandlePoll(const TwrFrame& f, uint64_t rx_ts);
  void HandleFinal(const TwrFrame& f, uint64_t rx_ts);
  TagEntry* FindTag(uint16_t tag);
  TagEntry* InsertTag(uint16_t tag);

  hal::Radio* radio_;
  Settings settings_;
  bool running_ = false;
  uint8_t seq_ = 0;
  uint32_t use_clock_ = 0;
  std::array<TagEntry, kAnchorTrackedTags> tags_{};
  std::array<uint8_t, hal::kMaxFramePayloadBytes> buf_{};
  AnchorCounters counters_;
};

}  // namespace uwb
