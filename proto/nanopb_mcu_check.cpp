// Compile check: the nanopb structs and codec used the way firmware uses them, built with the MCU
// flags (-fno-exceptions -fno-rtti, see UWB_MCU_FLAGS): static storage, no heap, no callbacks.
// Built as part of `all`; nothing links it.
#include <pb_decode.h>
#include <pb_encode.h>

#include <cstddef>
#include <cstdint>

#include "uwb/v1/device.npb.h"

namespace uwb {

size_t EncodeHeartbeatForMcuCheck(uint8_t* buf, size_t size) {
  static uwb_v1_Uplink up = uwb_v1_Uplink_init_zero;
  up.items_count = 1;
  up.items[0].which_item = uwb_v1_UplinkMessage_heartbeat_tag;
  up.items[0].item.heartbeat.uptime_ms = 1;
  pb_ostream_t os = pb_ostream_from_buffer(buf, size);
  return pb_encode(&os, uwb_v1_Uplink_fields, &up) ? os.bytes_written : 0;
}

bool DecodeDownlinkForMcuCheck(const uint8_t* buf, size_t size) {
  static uwb_v1_Downlink down = uwb_v1_Downlink_init_zero;
  pb_istream_t is = pb_istream_from_buffer(buf, size);
  return pb_decode(&is, uwb_v1_Downlink_fields, &down);
}

}  // namespace uwb
