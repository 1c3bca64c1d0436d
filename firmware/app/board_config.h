// BoardConfig: the configuration a board runs with, as the gateway's ConfigPush carries it, plus
// the validation that decides whether a ConfigPush may replace the running one.
//
// ConfigFromPush() is all-or-nothing: it writes `*out` only when every field is valid, otherwise it
// returns kInvalidArgument with a static message naming the field, and the caller keeps its old
// config. ConfigResultOf() turns any config verdict into the ConfigAck result. Absent FilterSettings fields keep `base.filter`'s
// value; an absent schedule or PHY keeps `base`'s. The persistent form of a config is its ConfigPush
// parts' encodings (ConfigToPart + EncodeConfigPush; board.h), so stored records are the protocol's bytes.
// Anchor values are checked with the gateway's own check (core/geometry/anchor_limits.h: |x|, |y|,
// |z| <= 10 km, antenna delay <= 65535, |range bias| <= 10 m, all finite), so a board never refuses
// an anchor the gateway accepted; the detail is then that check's message ("x_m: beyond 10 km ...").
// Site bounds (ConfigPush.bounds) become `BoardConfig::bounds` after SiteBounds::Validate and the same
// 10 km coordinate limit; an absent `bounds` means no bounds (the push replaces them too).
//
// Units: metres (site frame), microseconds, ticks. Fixed size, no heap; pure functions.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "core/estimation/filter_settings.h"
#include "core/geometry/site_bounds.h"
#include "firmware/app/twr_timing.h"
#include "firmware/hal/radio.h"
#include "uwb/v1/device.npb.h"

namespace uwb {

// A board's anchor table: the whole table of one config revision, on every board (tag or anchor).
inline constexpr size_t kMaxSiteAnchors = 64;
// One ConfigPush (one part of a revision) carries at most this many (= ConfigPush.anchors
// max_count, device.options); a revision's table travels in up to kMaxConfigParts parts.
inline constexpr size_t kMaxPartAnchors = 24;
inline constexpr size_t kMaxConfigParts = 8;  // ConfigPush.part_count limit
// The anchors per part the gateway sends and the stored record uses (ConfigPartCount): all a part
// can hold. The largest part 0 (24 anchors of the widest values, 16 bounds vertices, a
// calibration plan with 8 initiator bytes, every filter field) is 1 100 bytes, 1 106 as one
// DownlinkMessage in a Downlink: within the 1 196-byte sealed payload (board_config_test states it;
// nanopb's bound, 1 241, counts every varint at 5 bytes).
inline constexpr size_t kAnchorsPerPart = kMaxPartAnchors;
static_assert(kAnchorsPerPart <= kMaxPartAnchors && kAnchorsPerPart * kMaxConfigParts >= kMaxSiteAnchors);
// CalibrationPlan.initiator_bits: one bit per anchor of the table.
inline constexpr size_t kMaxInitiatorBytes = kMaxSiteAnchors / 8;
// Tables of up to this many anchors name initiators in CalibrationPlan.initiator_mask, larger ones
// in initiator_bits (the gateway's and ConfigToPart's choice; a board reads either).
inline constexpr size_t kMaxMaskAnchors = 24;
// Largest RangingSchedule.frame_divider: a slot used once every 100 superframes.
inline constexpr uint32_t kMaxFrameDivider = 100;
// The largest encoded ConfigPush (one part; nanopb's bound).
inline constexpr size_t kMaxConfigPushBytes = uwb_v1_ConfigPush_size;

struct AnchorEntry {
  uint16_t id = 0;            // short address, 1..0xFFFE
  float x_m = 0, y_m = 0, z_m = 0;
  uint16_t antenna_delay_ticks = 16385;
  float range_bias_m = 0;
};

struct TdmaSchedule {
  uint32_t superframe_period_us = 100000;  // 10 Hz
  uint32_t slot_index = 0;
  uint32_t slot_count = 1;
  uint32_t slot_length_us = 3000;
  float report_rate_hz = 0;  // 0 = one report datagram per round
  // Adaptive rates: the slot is used in superframe k (k = floor(t / superframe_period)) only when
  // k % frame_divider == frame_offset; 0 or 1 = every superframe (then frame_offset is 0).
  uint32_t frame_divider = 0;  // 0..100
  uint32_t frame_offset = 0;   // [0, frame_divider)

  friend bool operator==(const TdmaSchedule&, const TdmaSchedule&) = default;
};

// A calibration run's anchor-to-anchor ranging (ConfigPush.calibration, issue 13): calibration
// slot i of every superframe starts first_slot_start_us + i x slot_length_us after its start and
// belongs to the i-th anchor of the table whose `initiators` bit is set (CalibrationPlan's
// initiator_bits, or its initiator_mask when that is empty). run_id 0: no run.
struct CalibrationConfig {
  uint32_t run_id = 0;
  uint32_t rounds = 0;               // passes over every peer, 1..1000
  uint32_t first_slot_start_us = 0;  // from the superframe start, us
  uint32_t slot_length_us = 0;
  uint64_t initiators = 0;           // bit j: anchors[j] initiates
  bool active() const { return run_id != 0; }
  friend bool operator==(const CalibrationConfig&, const CalibrationConfig&) = default;
};
inline constexpr uint32_t kMaxCalibrationRounds = 1000;

struct BoardConfig {
  uint32_t revision = 0;  // 0: nothing applied yet (factory)
  uint8_t anchor_count = 0;
  std::array<AnchorEntry, kMaxSiteAnchors> anchors{};
  RangingMethod method = RangingMethod::kOneToManyDsTwr;
  TdmaSchedule schedule;
  hal::PhyConfig phy;
  FilterSettings filter;
  // Where the tag can be (site frame, metres); empty = no bounds. Valid (SiteBounds::Validate) once
  // ConfigFromPush accepted it. The tag app hands it to its TagTracker.
  SiteBounds bounds;
  CalibrationConfig calibration;  // inactive unless the push carries a plan

  // Index of anchor `id` or -1.
  int FindAnchor(uint16_t id) const;
};

// The ConfigAck result of a verdict on a ConfigPush (the Status's message is the ack's
// error_detail): OK -> APPLIED, kInvalidArgument -> INVALID (a field is bad),
// kFailedPrecondition -> STALE (older than the config the board has), any other -> UNSUPPORTED
// (the board cannot apply it now, e.g. storage failed).
uwb_v1_ConfigResult ConfigResultOf(const Status& verdict);

// RangingSchedule -> method + TdmaSchedule (ConfigPush.schedule and TagSchedule.schedule): method
// known (UNSPECIFIED = one-to-many), superframe 1 ms .. 10 s, slot_count >= 1, slot_index <
// slot_count, slot_length_us >= 500 and slot_count x slot_length_us <= superframe, report rate
// 0 .. 1000 Hz, frame_divider 0..100 (0, an older gateway's or a stored config's absent field,
// means 1), frame_offset < frame_divider (0 when the divider is 0 or 1).
// kInvalidArgument with a static "schedule.<field>: ..." message; the outputs are written only
// when OK.
Status ScheduleFromProto(const uwb_v1_RangingSchedule& in, RangingMethod* method, TdmaSchedule* out);
void ScheduleToProto(RangingMethod method, const TdmaSchedule& in, uwb_v1_RangingSchedule* out);

// Validates a whole revision against the rules in board_config.cpp and, when valid, writes the
// new config: `head` is its part 0 (revision, schedule, phy, filter, bounds, calibration; its own
// anchors are not read) and `anchors` the whole table, assembled from every part
// (config_assembly.h). kInvalidArgument with a static message naming the field otherwise.
Status ConfigFromParts(const uwb_v1_ConfigPush& head, std::span<const uwb_v1_AnchorConfig> anchors,
                       const BoardConfig& base, BoardConfig* out);
// A single-datagram ConfigPush (part_count 0 or 1): CheckConfigPart, then ConfigFromParts with its
// own anchors. A part of a multi-part revision is kInvalidArgument here.
Status ConfigFromPush(const uwb_v1_ConfigPush& push, const BoardConfig& base, BoardConfig* out);
// The rules on one part taken alone: revision > 0, part_count <= kMaxConfigParts, part <
// part_count (0 = 1), anchors_offset + anchors <= kMaxSiteAnchors, part 0 at offset 0, no
// schedule/phy/filter/bounds/calibration outside part 0. kInvalidArgument with a static message.
Status CheckConfigPart(const uwb_v1_ConfigPush& part);
// ConfigPush.bounds -> SiteBounds: kInvalidArgument with a static "bounds..." message for a
// coordinate that is not finite or beyond 10 km, a height range with only one end, or a polygon
// SiteBounds::Validate refuses. `*out` is written only when OK.
Status BoundsFromPush(const uwb_v1_SiteBoundsConfig& in, SiteBounds* out);
// ConfigPush.calibration against the rest of the push (`config`: its anchors and schedule already
// parsed): run_id > 0, rounds 1..1000, slot_length_us >= kMinCalibrationSlotUs, initiators
// (initiator_bits when non-empty, at most 8 bytes; initiator_mask otherwise) naming at least one
// anchor and none beyond the table, every slot inside the superframe. kInvalidArgument with a
// static "calibration..." message; `*out` written only when OK.
inline constexpr uint32_t kMinCalibrationSlotUs = 1600;  // one DS-TWR exchange (tdma.h, default timing)
Status CalibrationFromPush(const uwb_v1_CalibrationPlan& in, const BoardConfig& config, CalibrationConfig* out);
// The calibration slot (0..) of the anchor with short address `address` in `config`'s run, -1 when
// there is no run or it does not initiate.
int CalibrationSlotOf(const BoardConfig& config, uint16_t address);
// The parts `config` travels and is stored in: ceil(anchor_count / kAnchorsPerPart), at least 1.
size_t ConfigPartCount(const BoardConfig& config);
// Part `part` (< ConfigPartCount) of the ConfigPush describing `config`: anchors [part x
// kAnchorsPerPart, ...) and, in part 0, every setting (every filter field present). part and
// part_count are left 0 for a single part (the encoding of a pre-multi-part push).
void ConfigToPart(const BoardConfig& config, size_t part, uwb_v1_ConfigPush* out);

// nanopb encode/decode of a ConfigPush into caller buffers.
Result<size_t> EncodeConfigPush(const uwb_v1_ConfigPush& push, std::span<uint8_t> out);
Status DecodeConfigPush(std::span<const uint8_t> in, uwb_v1_ConfigPush* out);

}  // namespace uwb
