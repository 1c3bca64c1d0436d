// The provisioning console on UART0 (the DevKit's USB-to-UART bridge, 115200 8N1): a task that
// reads lines and answers them with the portable protocol of firmware/app/provisioning.h, plus one
// platform command:
//   info   "ok firmware=<version> slot=<n> radio=<ok|message> board_key=<fingerprint|none>
//           wifi=<up|down>"
// Lines may carry the console's frame check (" *XXXX", provisioning.h), info's included; `show`
// reports the board's key fingerprint (board_key=) once the firmware task has published it.
// `save` writes the staged record to NVS (provisioning_store.h); it takes effect at the next boot
// (`reboot`). The console edits its own copy of the record, never the running Board's.
// ESP_LOG output shares the UART: replies are whole lines starting "ok" or "error", log lines start
// with a level letter and a timestamp ("I (1234) uwb: ...").
#pragma once

#include "core/protocol/session_keys.h"
#include "firmware/app/provisioning.h"

namespace uwb::esp32 {

class WifiUdp;

// Starts the console task with `record` (copied) as the record being edited.
void StartSerialConsole(const ProvisioningRecord& record);

// The firmware task's state for `info` (copied under a lock; any thread).
void PublishConsoleStatus(const char* radio_status, const PublicKey* board_key, int image_slot,
                          const WifiUdp* udp);

}  // namespace uwb::esp32
