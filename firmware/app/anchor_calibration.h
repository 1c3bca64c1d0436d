// AnchorCalibration: an anchor's part of a calibration run (issue 13; ConfigPush.calibration,
// docs/protocol.md "Calibration run"). In its calibration slot the anchor is a DS-TWR initiator
// (the tag's TagRanging state machine) towards the other anchors of the table, as many as fit the
// slot (MaxAnchorsForSlot, DS-TWR), moving on by that many every slot; the rest of the time it is a
// responder (the Board's AnchorResponder). Each slot's ranges go up as one AnchorRangeReport.
// After rounds x ceil((n - 1) / m) slots it stops initiating. A new config with the same run_id
// keeps the count; another run_id starts over; none stops.
//
// Memory: fixed size, no heap. Threading: one execution context (the board's). The radio and the
// sink are borrowed; the caller routes radio events here while busy() and gives the radio back to
// its responder after.
#pragma once

#include <cstdint>

#include "firmware/app/board_config.h"
#include "firmware/app/tag_ranging.h"
#include "firmware/app/uplink_sink.h"

namespace uwb {

struct CalibrationCounters {
  uint32_t slots = 0;        // slots ranged in the current run
  uint32_t reports = 0;      // AnchorRangeReports queued
  uint32_t ok_ranges = 0;
};

class AnchorCalibration {
 public:
  AnchorCalibration(hal::Radio* radio, UplinkSink* sink) : ranging_(radio), sink_(sink) {}

  // The running config (REQUIRES !busy()). Keeps the count when the run_id is unchanged.
  void Configure(const BoardConfig& config, uint16_t address, uint16_t pan, uint16_t tx_antenna_delay_ticks);
  // Start (ns) of this anchor's next calibration slot at or after now_ns; INT64_MAX when it has
  // none (no run, not an initiator, no peers, or every slot done).
  int64_t NextSlotNs(int64_t now_ns) const;
  // Starts the slot's ranging; returns the radio timeout (us), kNoTimeout when nothing started.
  uint32_t StartSlot(int64_t now_ns);
  // A radio or timer event while busy(); returns the next timeout, kNoTimeout once the slot ended
  // (its report then queued and flushed).
  uint32_t OnEvent(hal::RadioEvent event, int64_t now_ns);
  void Abort() { ranging_.Abort(); }

  bool busy() const { return ranging_.busy(); }
  uint32_t total_slots() const { return total_slots_; }
  const CalibrationCounters& counters() const { return counters_; }

 private:
  void Report(int64_t now_ns);

  TagRanging ranging_;
  UplinkSink* sink_;
  CalibrationConfig plan_;
  uint32_t superframe_us_ = 0;
  int slot_ = -1;                 // this anchor's calibration slot, -1: none
  uint8_t peer_count_ = 0;
  std::array<uint16_t, kMaxSiteAnchors> peers_{};
  uint8_t per_slot_ = 1;          // peers polled per slot
  uint32_t total_slots_ = 0;
  CalibrationCounters counters_;
};

}  // namespace uwb
