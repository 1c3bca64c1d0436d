// SerialConsole: the host side of a board's provisioning console (firmware/app/provisioning.h):
// a serial device (USB-UART, or any tty / pty) opened raw at 115200 8N1, one command line out, the
// board's one-line reply back.
//
// Command() writes `line` framed (" *XXXX", the console's CRC-16/CCITT-FALSE check,
// firmware/app/provisioning.h) + "\n" and reads lines until one starts with "ok" or "error" (boot
// logs and other platform chatter in between are skipped and kept in skipped()); the reply must
// come within the timeout and carry a correct check, which is removed. A reply "error <what>:
// <why>" is returned as kInvalidArgument with the board's text; a reply without a check or with a
// wrong one is kDataLoss; no reply in time, or an I/O failure, is kUnavailable naming the device.
// Owns its file descriptor. Not thread-safe.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace uwb {

class SerialConsole {
 public:
  // Opens `path` (e.g. /dev/ttyUSB0). A tty is switched to raw 115200 8N1; anything else that can
  // be read and written (a FIFO pair in tests) is used as it is.
  static Result<SerialConsole> Open(const std::string& path);
  SerialConsole(SerialConsole&& other) noexcept;
  SerialConsole& operator=(SerialConsole&& other) noexcept;
  SerialConsole(const SerialConsole&) = delete;
  SerialConsole& operator=(const SerialConsole&) = delete;
  ~SerialConsole();

  // The reply line ("ok ...") of one command, without its line terminator.
  Result<std::string> Command(const std::string& line, std::chrono::milliseconds timeout);
  const std::vector<std::string>& skipped() const { return skipped_; }
  // Writes `line` exactly as given (no check added: a person's line, or one framed already) and
  // returns the next "ok"/"error" line as received, its frame not checked (diagnostics, tests).
  Result<std::string> SendLine(const std::string& line, std::chrono::milliseconds timeout);

  // `line` + " *XXXX" (its check); and a reply's body after checking its frame (kDataLoss if it
  // has none or a wrong one).
  static std::string Framed(const std::string& line);
  static Result<std::string> Unframe(const std::string& reply);

 private:
  SerialConsole(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  Result<std::string> ReadLine(std::chrono::steady_clock::time_point deadline);

  int fd_ = -1;
  std::string path_;
  std::string pending_;  // bytes read past the last line
  std::vector<std::string> skipped_;
};

}  // namespace uwb
