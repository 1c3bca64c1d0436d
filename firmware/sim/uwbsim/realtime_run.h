// Real-time mode of uwbsim: every board runs the firmware against the simulated medium with
// virtual time paced to the wall clock, and talks real UDP to the gateway: one non-blocking socket
// per board (its own source port, like a real board; with a gateway on 127/8 also its own source
// address 127.0.0.2, 127.0.0.3, ..., so per-source limits see boards), IPv4 or IPv6 from the
// gateway address.
// Host-only (POSIX sockets). Runs until `duration_s` (0: until SIGINT/SIGTERM).
#pragma once

#include <cstdint>
#include <string>

#include "core/protocol/session_keys.h"
#include "firmware/sim/scenario.h"
#include "firmware/sim/uwbsim/sim_site.h"

namespace uwb::sim {

struct RealtimeOptions {
  std::string gateway_host;
  std::string gateway_port = "7710";
  double duration_s = 0;
  SiteOptions site;  // gateway = true and gateway_public_key are set by the caller
  bool verbose = true;
  // Every board's console on a pseudo-terminal (PtyConsole); uwbsim prints
  // "uwbsim: board 0x... console PATH" for each. A "reboot" there restarts the board with the
  // record saved on its console (the record's gateway address is kept, but datagrams still go
  // to --gateway).
  bool console_ptys = false;
};

// Splits "host:port" / "[v6addr]:port" / "host" (port stays default). False for a malformed one.
bool ParseHostPort(const std::string& text, std::string* host, std::string* port);
// Reads 64 hex digits (whitespace ignored), as uwbd writes <state-dir>/gateway.pub.
bool LoadPublicKeyHex(const std::string& path, PublicKey* out, std::string* error);

// 0 on a clean stop; otherwise prints nothing and returns non-zero with `*error`.
int RunRealtime(const Scenario& scenario, const RealtimeOptions& options, std::string* error);

}  // namespace uwb::sim
