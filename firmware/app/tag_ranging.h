// TagRanging: the TWR initiator state machine of a tag (Crazyflie lpsTwrTag style:
// OnEvent(event) -> next timeout in us).
//
// One call of StartRound() ranges once to every anchor of the settings with the configured method:
//   kSsTwr           per anchor: unicast poll, response; ToF = (Ra - Db (1 - c)) / 2 with c the
//                    radio's clock-offset diagnostic of the response (2 frames per anchor).
//   kDsTwr           per anchor: unicast poll, response, final (delayed, its TX time known in
//                    advance), report carrying the final's RX time; asymmetric DS-TWR (4 per anchor).
//   kOneToManyDsTwr  one broadcast poll naming the anchors in slot order, N responses in their slots,
//                    one broadcast final at a fixed delayed time: N + 2 frames. Each response carries
//                    the anchor's RX time of the tag's PREVIOUS final, so round k yields the ranges
//                    of round k - 1 (one round of latency; with N = 5 and the default TwrTiming the
//                    round is ~1.9 ms from the poll's preamble to the end of the final).
// A lost, late, unexpected, misaddressed or corrupt frame only costs that anchor its range this
// round (status kTimeout/kRxError in the result); every wait is bounded by a timeout, so a round
// always ends. When busy() turns false the result is available from result().
//
// Memory: fixed size, no heap. Threading: one execution context. The radio is borrowed; the caller
// must have configured its antenna delays to `tx_antenna_delay_ticks` (TX) as given here.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware/app/anchor_responder.h"
#include "firmware/app/twr_frames.h"
#include "firmware/app/twr_timing.h"
#include "firmware/hal/radio.h"

namespace uwb {

// Outcome of one anchor's exchange in a round. Not the wire enum: TagApp maps it to
// uwb_v1_RangeStatus with RangeStatusOf() (tag_app.h), case by case, so these numbers mean nothing
// outside the firmware and need not follow the protocol's.
enum class SampleStatus : uint8_t { kOk, kTimeout, kRxError, kImplausible };

struct RangeSample {
  uint16_t anchor = 0;
  SampleStatus status = SampleStatus::kTimeout;
  double tof_ticks = 0;    // raw time of flight from the TWR formula
  double range_m = 0;      // tof_ticks x kMetresPerDeviceTick (no bias correction)
  float rx_dbm = 0;        // of the response at the tag
  float fp_dbm = 0;
  float clock_offset_ppm = 0;  // anchor relative to tag (hal sign)
  double reply_ticks = 0;      // Db: the anchor's reply time, anchor ticks (diagnostics)
};

struct RoundResult {
  bool has_ranges = false;     // false for the first one-to-many round (nothing to report yet)
  uint32_t round_id = 0;       // the round the ranges belong to
  uint64_t poll_tx_ticks = 0;  // tag device time of that round's poll
  size_t count = 0;
  std::array<RangeSample, kMaxPollAnchors> samples{};
  uint32_t frames_sent = 0;    // this round
  uint32_t frames_received = 0;
  uint32_t rx_errors = 0;
  uint32_t rx_timeouts = 0;
};

struct TagRangingCounters {
  uint32_t rounds = 0;
  uint32_t late_tx = 0;
  uint32_t bad_frames = 0;        // failed strict decoding
  uint32_t unexpected_frames = 0; // decoded, but wrong function/address/round/anchor or duplicate
  uint32_t rx_errors = 0;
  uint32_t timeouts = 0;          // waits that ended by timeout
};

class TagRanging {
 public:
  struct Settings {
    uint16_t address = 0;
    uint16_t pan = 0xDECA;
    uint16_t tx_antenna_delay_ticks = 16385;
    RangingMethod method = RangingMethod::kOneToManyDsTwr;
    TwrTiming timing;
    uint8_t anchor_count = 0;
    std::array<uint16_t, kMaxPollAnchors> anchors{};
  };

  explicit TagRanging(hal::Radio* radio) : radio_(radio) {}

  // New settings; only while !busy() (else kFailedPrecondition). Forgets the previous round.
  Status Configure(const Settings& settings);
  // A new anchor list (poll order), the rest of the settings kept; only while !busy() (else
  // kFailedPrecondition), at most kMaxPollAnchors (else kInvalidArgument). Unlike Configure() it
  // keeps the previous round: one-to-many, the next round completes the ranges of the anchors that
  // are in both lists (the result names only those), so an anchor set that changes in one place
  // costs that place's range, not the round's.
  Status SetAnchors(std::span<const uint16_t> anchors);
  const Settings& settings() const { return settings_; }

  // Starts a round now; returns the next timeout (us). kNoTimeout and no round if busy or no anchors.
  uint32_t StartRound();
  // Handles one event while busy; returns the next timeout in us (kNoTimeout once the round ended).
  uint32_t OnEvent(hal::RadioEvent event);
  // Aborts a round in progress (radio idle) and forgets the previous round.
  void Abort();

  bool busy() const { return state_ != State::kIdle; }
  // The last completed round's result.
  const RoundResult& result() const { return result_; }
  const TagRangingCounters& counters() const { return counters_; }

 private:
  enum class State : uint8_t {
    kIdle, kPollTx, kCollect, kFinalTx, kWaitResponse, kDsFinalTx, kWaitReport
  };
  struct AnchorSlot {
    bool valid = false;
    uint64_t response_rx = 0, poll_rx = 0, response_tx = 0;
    hal::RxDiagnostics diag;
  };
  struct RoundMemory {
    bool valid = false;  // poll and final both sent
    uint8_t round = 0;
    uint64_t poll_tx = 0, final_tx = 0;
    uint8_t count = 0;
    std::array<uint16_t, kMaxPollAnchors> anchors{};
    std::array<AnchorSlot, kMaxPollAnchors> slots{};
  };

  uint32_t Remaining(uint64_t deadline_ticks) const;
  bool ReadFrame(TwrFrame* f);
  // Ignored: StartReceive fails only while a transmission is pending; its kPacketSent event or the
  // round's timeout moves the round on.
  void Listen() { radio_->StartReceive(0).IgnoreError(); }
  uint32_t Finish();
  // One-to-many
  uint32_t StartOneToMany();
  uint32_t OnCollect(hal::RadioEvent event);
  uint32_t SendBroadcastFinal();
  void FinishOneToMany(bool final_sent);
  // Per-anchor methods
  uint32_t StartExchange();
  uint32_t NextAnchor(SampleStatus status);
  uint32_t OnWaitResponse(hal::RadioEvent event);
  uint32_t OnWaitReport(hal::RadioEvent event);
  void BeginResult(uint32_t round_id, uint64_t poll_tx);

  hal::Radio* radio_;
  Settings settings_;
  State state_ = State::kIdle;
  uint8_t round_ = 0;
  uint32_t round_id_ = 0;  // 32-bit round counter (the u8 on air is its low byte)
  uint8_t seq_ = 0;
  uint64_t poll_tx_ = 0, final_req_ = 0, deadline_ = 0;
  size_t index_ = 0;       // per-anchor methods: current anchor
  AnchorSlot exchange_;    // per-anchor methods: current response
  RoundMemory cur_, prev_;
  RoundResult result_;
  RoundResult pending_;    // being filled
  std::array<uint8_t, hal::kMaxFramePayloadBytes> buf_{};
  TagRangingCounters counters_;
};

}  // namespace uwb
