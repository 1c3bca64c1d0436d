// Types shared by the calibration solvers (issue 13): inter-anchor range samples as they arrive from a
// calibration run, per-board flags, and how a board is named in messages.
//
// Units: metres, dBm, DW3000 device ticks (1 / (128 x 499.2 MHz) ~= 15.65 ps; light travels
// kMetresPerDeviceTick ~= 4.69 mm per tick). Positions are in the site frame (x, y, z up), metres.
// Board ids are the boards' 64-bit ids (the store's device ids). Thread-safety: plain values.
#pragma once

#include <cstdint>
#include <limits>
#include <string>

namespace uwb::calibration {

using BoardId = uint64_t;

// One DS-TWR range between two boards, as measured (not corrected for anything). The order of a and b
// does not matter (i->j and j->i samples of a pair are pooled).
struct RangeSample {
  BoardId a = 0;
  BoardId b = 0;
  double range_m = 0;  // measured range, metres (finite, >= 0; anything else is rejected, named)
  // Received level of the frame the range was timestamped on (dBm), for the power-dependent range bias
  // (core/ranging/range_bias.h). NaN: unknown, the bias is not corrected (the pair is flagged).
  double rx_dbm = std::numeric_limits<double>::quiet_NaN();
  // Number of ranging rounds averaged into range_m by the caller (1 for a single range). It weights the
  // sample; 0 is rejected.
  uint32_t rounds = 1;
};

// Per-board flags (bit set in BoardDelay::flags / BoardPosition::flags).
enum BoardFlag : uint32_t {
  kFlagNoData = 1u << 0,          // no accepted range with any other board: not estimated
  kFlagNoPosition = 1u << 1,      // delay solver: the survey has no position for it: not estimated
  kFlagSuspectPosition = 1u << 2, // residuals show a position error (moved anchor or wrong survey)
  kFlagRejectedPairs = 1u << 3,   // at least one of its pairs was rejected by the robust loss (NLOS?)
  kFlagLowConfidence = 1u << 4,   // sigma above the options' confidence limit
  kFlagFewPairs = 1u << 5,        // self-survey: fewer pairs than needed for a unique position
  kFlagNoPowerCorrection = 1u << 6,  // some of its ranges came without rx power: bias not corrected
  kFlagFixed = 1u << 7,           // self-survey: every coordinate fixed; delay solver: delay given, held
};

// "board 0x0000000000000002" (the API's BoardIdText spelling).
std::string BoardName(BoardId id);
// "kFlagSuspectPosition|kFlagRejectedPairs" style list: "suspect_position,rejected_pairs"; "" for 0.
std::string FlagNames(uint32_t flags);

}  // namespace uwb::calibration
