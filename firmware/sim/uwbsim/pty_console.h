// PtyConsole: a simulated board's USB serial console as a pseudo-terminal (openpty), running the
// firmware's provisioning console (firmware/app/provisioning.h) like the ESP32 port does on UART0.
// A tool opens slave_path() as it would /dev/ttyUSB0 (`uwbctl provision --serial PATH`).
//
// The pty starts raw (no echo, no line editing: a UART); lines end with "\n" or "\r"; replies are
// written with "\r\n". The stored record lives in RAM (the simulated NVS): "save" commits the
// staged record and the platform is told at the next "reboot" (Poll() returns kReboot), when it
// re-provisions and reboots the board. The platform's "info" line is answered here too.
// Host-only (POSIX). Owns both pty file descriptors. Not thread-safe: the simulation thread.
#pragma once

#include <memory>
#include <string>

#include "core/common/status.h"
#include "firmware/app/provisioning.h"

namespace uwb::sim {

class PtyConsole {
 public:
  // A pty whose console starts with `record` stored (a factory-new board: the defaults).
  static Result<std::unique_ptr<PtyConsole>> Open(const ProvisioningRecord& record);
  ~PtyConsole();
  PtyConsole(const PtyConsole&) = delete;
  PtyConsole& operator=(const PtyConsole&) = delete;

  const std::string& slave_path() const { return slave_path_; }

  enum class Event { kNone, kReboot };
  // Reads what is there (never blocks), answers every complete line. `board_key`: the board's
  // identity public key for show's board_key= (null: none yet). kReboot after "reboot" was
  // answered: the platform restarts the board with stored().
  Event Poll(const PublicKey* board_key);
  const ProvisioningRecord& stored() const { return console_.stored; }
  uint32_t lines() const { return lines_; }

 private:
  PtyConsole(int master, int slave, std::string path, const ProvisioningRecord& record);
  void WriteLine(const char* text);

  int master_ = -1;
  int slave_ = -1;  // kept open so the master never sees a hang-up between tool sessions
  std::string slave_path_;
  ProvisioningConsole console_;
  std::string line_;
  bool overflow_ = false;
  uint32_t lines_ = 0;
};

}  // namespace uwb::sim
