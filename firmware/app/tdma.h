// TDMA superframe arithmetic: a tag ranges only inside its own slot.
//
// The superframe repeats every superframe_period_us on the board clock (hal::Clock, ns); slot i
// starts i * slot_length_us after each superframe start. Boards share the superframe origin 0 of
// their clocks: in the simulator every board's clock is the shared virtual time; on hardware the
// origin comes from a synchronised time base (not part of this issue). Pure, constexpr-friendly.
#pragma once

#include <cstdint>

#include "firmware/app/board_config.h"

namespace uwb {

// Start (ns) of this board's next slot at or after now_ns.
int64_t NextSlotStartNs(const TdmaSchedule& schedule, int64_t now_ns);
// True when [t_ns, t_ns + duration_ns) lies inside one of this board's slots.
bool InsideOwnSlot(const TdmaSchedule& schedule, int64_t t_ns, int64_t duration_ns);

}  // namespace uwb
