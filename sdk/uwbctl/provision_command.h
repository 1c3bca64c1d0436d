// `uwbctl provision --port DEVICE [--role anchor|tag] [--device-id HEX16] [--short N] [--pan N]
//  [--antenna-delay TX,RX] [--gateway A.B.C.D:PORT|none] [--gateway-key gateway.pub]
//  [--wifi-ssid SSID] [--wifi-password-file FILE] [--no-reboot] [--timeout SECONDS]`:
// provisions a board over its serial console (firmware/app/provisioning.h; the ESP32 board's USB
// UART at 115200 8N1, docs/hardware.md): shows the record, sets the given fields, saves, shows it
// again and reboots the board (unless --no-reboot). The Wi-Fi password is read from a file so it
// does not appear in the process list or shell history.
// stdout: the record before and after. stderr: the commands sent (password masked) and errors.
// Exit codes: 0 success, 1 usage error, 2 bad input or a command the board refused (named, with
// its reason; nothing is saved then), 4 the port cannot be opened or the board does not answer.
// Docs: docs/operations.md ("Provisioning a board over USB").
#pragma once

#include <CLI/CLI.hpp>

namespace uwb {

void AddProvisionCommand(CLI::App& app, int* exit_code);

}  // namespace uwb
