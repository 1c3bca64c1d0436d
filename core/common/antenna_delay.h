// The nominal DW3000 antenna delay (Qorvo's example value), DW3000 ticks (15.65 ps): what a board
// and the survey use until a calibration says otherwise. Shared by the firmware's board settings
// and the daemon's store. Header only, plain constant.
#pragma once

#include <cstdint>

namespace uwb {

inline constexpr uint16_t kDefaultAntennaDelayTicks = 16385;

}  // namespace uwb
