// TagApp: the tag's application layer on top of TagRanging: anchor table and EKF (core TagTracker)
// from the BoardConfig, TDMA slot timing, and RangeReport/PositionReport items for the gateway.
//
// For every round: each OK range is corrected for the power-dependent bias (core
// CorrectRangeForPower with the response's RX level) and fed to the tracker at the time of the round
// it belongs to; a RangeReport (every anchor, with status) and, with a fix, a PositionReport are
// queued to the UplinkSink (the GatewaySession in a board), which is flushed every 1/report_rate_hz (every round when 0).
// Anchors: with a TagSchedule (SetTagSchedule) naming anchors, exactly those, in its order. Else
// the whole table of the config (no TagSchedule, or one with an empty set: the discovery round);
// with more anchors (n) than fit in one round (m, MaxAnchorsForSlot in tdma.h), m - 1 places go to
// the nearest anchors to the current estimate or, without a fix, to the recently heard ones
// (strongest first), and the remaining places rotate through the rest of the table (discovery
// rotation: every anchor is polled in turn). The choice moves on every second round, so one-to-many
// piggybacks complete; with nothing heard every anchor is polled within 2 x ceil(n / m) rounds.
// Slot and rate: the TagSchedule's when there is one, else the config's.
//
// Memory: fixed size (the tracker dominates), no heap. Threading: one execution context.
#pragma once

#include <array>
#include <cstdint>

#include "core/estimation/anchor_table.h"
#include "core/estimation/tag_tracker.h"
#include "firmware/app/board_config.h"
#include "firmware/app/board_observer.h"
#include "firmware/app/tag_ranging.h"
#include "firmware/app/tag_schedule.h"
#include "firmware/app/uplink_sink.h"

namespace uwb {

// The RangeMeasurement.status a tag reports for a sample: kOk becomes RANGE_STATUS_NLOS_SUSPECTED
// when the tracker suspected NLOS for it, else RANGE_STATUS_OK; the others map one to one.
uwb_v1_RangeStatus RangeStatusOf(SampleStatus status, bool nlos_suspected);

class TagApp {
 public:
  // `reports` may be null (no reports are made). Borrowed.
  TagApp(hal::Radio* radio, UplinkSink* reports);

  // New config (between rounds only; REQUIRES !ranging().busy()). Resets the track when the anchors
  // changed. Drops a TagSchedule of another config revision.
  void Configure(const BoardConfig& config, uint16_t address, uint16_t pan,
                 uint16_t tx_antenna_delay_ticks);
  // The per-tag slot, rate and anchor set (between rounds only; REQUIRES !ranging().busy() and
  // `schedule` accepted by TagScheduleFromProto against the config Configure() got). The track is
  // kept: the anchors are the same table's.
  void SetTagSchedule(const TagScheduleConfig& schedule);
  // Back to the config's own slot and the whole table (REQUIRES !ranging().busy()).
  void ClearTagSchedule();
  bool has_tag_schedule() const { return has_tag_schedule_; }
  const TagScheduleConfig& tag_schedule() const { return tag_schedule_; }
  // The slot and rate in use: the TagSchedule's or the config's.
  const TdmaSchedule& schedule() const { return has_tag_schedule_ ? tag_schedule_.schedule : config_.schedule; }
  void SetObserver(BoardObserver* observer) { observer_ = observer; }

  // Start of the next round (board ns) at or after now.
  int64_t NextRoundNs(int64_t now_ns) const;
  // Starts a round; returns the radio timeout in us (kNoTimeout if it could not start).
  uint32_t StartRound(int64_t now_ns);
  // Forwards a radio/timer event to the running round; when the round ends, processes its result.
  uint32_t OnEvent(hal::RadioEvent event, int64_t now_ns);

  const TagRanging& ranging() const { return ranging_; }
  TagRanging& ranging() { return ranging_; }
  const TagTracker& tracker() const { return tracker_; }
  uint32_t rounds_with_ranges() const { return rounds_with_ranges_; }

 private:
  void SelectAnchors();
  void ProcessResult(int64_t now_ns);

  TagRanging ranging_;
  UplinkSink* session_;
  BoardObserver* observer_ = nullptr;
  BoardConfig config_;
  TagScheduleConfig tag_schedule_;
  bool has_tag_schedule_ = false;
  AnchorTable table_;
  TagTracker tracker_;
  uint16_t address_ = 0, pan_ = 0xDECA, tx_antd_ = 16385;
  std::array<int64_t, 4> round_start_ns_{};  // by round id % 4
  int64_t current_start_ns_ = 0;
  int64_t next_report_ns_ = 0;
  uint32_t rounds_with_ranges_ = 0;
  std::array<float, kMaxPollAnchors> corrected_{};
  std::array<MeasurementStatus, kMaxPollAnchors> statuses_{};
  struct Heard {
    uint32_t last_ok_round = 0;  // 0: never
    float rx_dbm = 0;
  };
  std::array<Heard, kMaxSiteAnchors> heard_{};  // by config index
  std::array<uint8_t, kMaxPollAnchors> selected_{};
  size_t selected_count_ = 0;
  size_t explore_ = 0;
};

}  // namespace uwb
