// BoardAcceptance: what a board would answer to a ConfigPush, decided by the board firmware's own
// check (firmware/app/board_config.h, config_assembly.h) on the bytes a board would decode. The gateway
// asks it before it accepts site settings, so that what the API accepts no board refuses.
// Pure function; thread-safe; allocates (gateway only).
#pragma once

#include "core/common/status.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

// OK, or the board's own verdict on the parts it would receive (SplitConfigPush, ConfigAssembly,
// ConfigFromParts): kInvalidArgument with its error detail, a static
// string (e.g. "schedule.superframe_period_us: outside 1 ms .. 10 s").
Status BoardAcceptance(const v1::ConfigPush& push);

}  // namespace uwb
