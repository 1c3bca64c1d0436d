// TDMA superframe arithmetic: a tag ranges only inside its own slot.
//
// The superframe repeats every superframe_period_us on the board clock (hal::Clock, ns); slot i
// starts i * slot_length_us after each superframe start. Boards share the superframe origin 0 of
// their clocks: in the simulator every board's clock is the shared virtual time; on hardware the
// origin comes from a synchronised time base (not part of this issue). Adaptive rates: with
// frame_divider d >= 2 the slot is used only in the superframes k = floor(t / period) with
// k % d == frame_offset (a tag at 1/d of the superframe rate); d = 0 or 1: every superframe.
// Pure functions; times before 0 have no slot.
#pragma once

#include <cstdint>

#include "firmware/app/board_config.h"
#include "firmware/app/twr_frames.h"
#include "firmware/app/twr_timing.h"

namespace uwb {

// Start (ns) of this board's next slot at or after now_ns (now_ns itself for a schedule with no
// period).
int64_t NextSlotStartNs(const TdmaSchedule& schedule, int64_t now_ns);
// True when [t_ns, t_ns + duration_ns) lies inside one of this board's slots (in a superframe the
// divider lets it use).
bool InsideOwnSlot(const TdmaSchedule& schedule, int64_t t_ns, int64_t duration_ns);

// Anchors one round can range to within a slot of slot_length_us with `method` and `timing`
// (1 .. kMaxPollAnchors): one-to-many (slot - 200 - first_reply - final_gap) / slot_spacing + 1,
// SS-TWR slot / (200 + first_reply + rx_tail), DS-TWR slot / (200 + first_reply + ds_final_reply
// + report_timeout), all in us, rounded down (200 us: a preamble before the first RMARKER and a
// tail after the last). With the default TwrTiming: one-to-many 2.5 ms -> 7, 3 ms -> 9.
size_t MaxAnchorsForSlot(RangingMethod method, const TwrTiming& timing, uint32_t slot_length_us);

// The inverse: microseconds of channel one round with `anchors` anchors (>= 1) occupies with `method`
// and `timing`, from the first preamble symbol to the last frame's end, by the same rule (so
// MaxAnchorsForSlot(method, timing, ExchangeDurationUs(method, timing, n)) >= n). No guard for clock
// error between boards is included: the planner adds it.
uint32_t ExchangeDurationUs(RangingMethod method, const TwrTiming& timing, size_t anchors);

}  // namespace uwb
