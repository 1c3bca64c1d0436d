// ConfigParts: a board's ConfigPush of one revision as the datagrams it travels in (docs/protocol.md,
// "Multi-part ConfigPush"; the board side is firmware/app/config_assembly.h).
//
// A push whose encoding, as one DownlinkMessage in a Downlink, fits the sealed payload (1 196 bytes)
// and that has at most 24 anchors is sent as it is (part_count absent, as before multi-part pushes).
// Otherwise its anchor table is cut into parts: part 0 carries the settings (schedule, phy,
// filter, bounds, calibration) and the first anchors, the others only revision, part, part_count,
// anchors_offset and their anchors. Each part takes as many anchors as fit (its measured encoded
// size, at most 24 per part). Pure functions; thread-safe.
#pragma once

#include <cstddef>
#include <vector>

#include "core/common/status.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

// The bytes a ConfigPush adds around itself as the only DownlinkMessage of a Downlink: two tags
// and two length prefixes (2 bytes each at these sizes).
inline constexpr size_t kDownlinkEnvelopeBytes = 6;

// The parts of `push` (its revision set). kInvalidArgument naming the problem: more than 64
// anchors, a part 0 that fits no anchor next to the settings, more than 8 parts.
Result<std::vector<v1::ConfigPush>> SplitConfigPush(const v1::ConfigPush& push);

}  // namespace uwb
