#include "firmware/sim/uwbsim/pty_console.h"

#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/protocol/session_keys.h"
#include "firmware/app/gateway_session.h"

namespace uwb::sim {

Result<std::unique_ptr<PtyConsole>> PtyConsole::Open(const ProvisioningRecord& record) {
  int master = -1, slave = -1;
  char name[256] = {};
  termios raw{};
  ::cfmakeraw(&raw);
  if (::openpty(&master, &slave, name, &raw, nullptr) != 0) {
    return Status(StatusCode::kUnavailable, std::string("openpty: ") + std::strerror(errno));
  }
  ::fcntl(master, F_SETFL, ::fcntl(master, F_GETFL) | O_NONBLOCK);
  ::fcntl(master, F_SETFD, FD_CLOEXEC);
  ::fcntl(slave, F_SETFD, FD_CLOEXEC);
  return std::unique_ptr<PtyConsole>(new PtyConsole(master, slave, name, record));
}

PtyConsole::PtyConsole(int master, int slave, std::string path, const ProvisioningRecord& record)
    : master_(master), slave_(slave), slave_path_(std::move(path)), console_(MakeProvisioningConsole(record)) {}

PtyConsole::~PtyConsole() {
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
}

void PtyConsole::WriteLine(const char* text) {
  std::string out = std::string(text) + "\r\n";
  size_t sent = 0;
  while (sent < out.size()) {
    const ssize_t n = ::write(master_, out.data() + sent, out.size() - sent);
    if (n <= 0) {
      if (n < 0 && errno == EINTR) continue;
      return;  // nobody reading and the pty buffer full: the reply is lost, like on a UART
    }
    sent += size_t(n);
  }
}

PtyConsole::Event PtyConsole::Poll(const PublicKey* board_key) {
  char buf[256];
  for (;;) {
    const ssize_t n = ::read(master_, buf, sizeof buf);
    if (n <= 0) return Event::kNone;  // EAGAIN: nothing more now
    for (ssize_t i = 0; i < n; ++i) {
      const char c = buf[i];
      if (c != '\r' && c != '\n') {
        if (line_.size() < kMaxConsoleLineBytes) line_.push_back(c);
        else overflow_ = true;
        continue;
      }
      if (overflow_) {
        WriteLine("error command: line too long");
      } else if (!line_.empty()) {
        ++lines_;
        const ConsoleFrame f = ParseConsoleFrame(line_.data(), line_.size());
        if (f.crc_ok && f.body_len == 4 && std::memcmp(f.body, "info", 4) == 0) {
          ConsoleReply r;
          const KeyFingerprint fp = board_key != nullptr ? FingerprintOf(*board_key) : KeyFingerprint{};
          std::snprintf(r.text.data(), r.text.size(), "ok firmware=%s slot=0 radio=sim board_key=%s wifi=sim",
                        kFirmwareVersion, board_key != nullptr ? fp.data() : "none");
          SealConsoleReply(&r, f.framed);
          WriteLine(r.text.data());
        } else {
          console_.board_key = board_key;
          const ConsoleReply r = HandleProvisioningLine(line_.data(), line_.size(), &console_);
          if (r.action == ConsoleAction::kSave) CommitSaved(&console_);  // the simulated NVS
          WriteLine(r.text.data());
          if (r.action == ConsoleAction::kReboot) {
            line_.clear();
            console_ = MakeProvisioningConsole(console_.stored);  // RAM edits do not survive
            return Event::kReboot;
          }
        }
      }
      line_.clear();
      overflow_ = false;
    }
  }
}

}  // namespace uwb::sim
