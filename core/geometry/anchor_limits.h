// Anchor limits: the one definition of which anchor values a board accepts in a ConfigPush, shared
// by the board's config check (firmware/app/board_config.cpp) and every gateway entry point (API,
// survey CSV import, Store), so that what the gateway accepts a board never refuses.
//
//   x_m, y_m, z_m         finite, |v| <= kMaxAnchorCoordinateM (10 km), metres, site frame
//   antenna_delay_ticks   0..kMaxAntennaDelayTicks (65535, the DW3000's 16-bit register);
//                         0 in a ConfigPush means the board's default (16385)
//   range_bias_m          finite, |v| <= kMaxAnchorRangeBiasM (10 m)
//   id (short address)    1..0xFFFE (0 is "none", 0xFFFF the broadcast address); unique in a push
//
// A double within the limits stays within them when narrowed to float (the ConfigPush carries
// floats): the limits are exactly representable and rounding is monotonic.
// Messages are static strings (core/common/status.h). Pure functions; thread-safe; no heap.
#pragma once

#include <cstdint>

#include "core/common/antenna_delay.h"  // kDefaultAntennaDelayTicks (0 in a ConfigPush)
#include "core/common/status.h"

namespace uwb {

inline constexpr double kMaxAnchorCoordinateM = 10000.0;
inline constexpr uint32_t kMaxAntennaDelayTicks = 0xFFFF;
inline constexpr double kMaxAnchorRangeBiasM = 10.0;

// One value, without naming the field (the caller does, in its own terms: "x", "anchor.x_m").
// kInvalidArgument with "not a finite number" or "beyond 10 km (|value| <= 10000 m)".
Status CheckAnchorCoordinate(double v_m);
// kInvalidArgument with "above 65535 (a 16-bit register)".
Status CheckAnchorAntennaDelay(uint64_t ticks);
// kInvalidArgument with "not a finite number" or "beyond 10 m (|value| <= 10 m)".
Status CheckAnchorRangeBias(double bias_m);
// The UWB short address a board gets at approval and anchors carry in a ConfigPush.
// kInvalidArgument with "outside 1..65534 (0 is none, 0xffff is broadcast)".
Status CheckShortAddress(uint64_t address);

enum class AnchorField : uint8_t { kNone, kX, kY, kZ, kAntennaDelay, kRangeBias };
// "x_m", "y_m", "z_m", "antenna_delay_ticks", "range_bias_m" ("" for kNone).
const char* AnchorFieldName(AnchorField field);

struct AnchorValues {
  double x_m = 0, y_m = 0, z_m = 0;
  uint64_t antenna_delay_ticks = 0;
  double range_bias_m = 0;
};

struct AnchorVerdict {
  AnchorField field = AnchorField::kNone;  // the first field at fault
  // Message "<field>: <reason>", e.g. "x_m: beyond 10 km (|x_m| <= 10000 m)".
  Status status;
  bool ok() const { return status.ok(); }
};

// Every field, in the order above.
AnchorVerdict CheckAnchorValues(const AnchorValues& values);

}  // namespace uwb
