#include "sdk/uwbctl/provision/serial_console.h"

#include <cctype>
#include <cstdio>

#include "core/common/crc16.h"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace uwb {
namespace {

Status Errno(const std::string& what) {
  return Status(StatusCode::kUnavailable, what + ": " + std::strerror(errno));
}

bool StartsWith(const std::string& s, const char* prefix) {
  const size_t n = std::strlen(prefix);
  return s.size() >= n && s.compare(0, n, prefix) == 0 && (s.size() == n || s[n] == ' ');
}

}  // namespace

Result<SerialConsole> SerialConsole::Open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) return Errno("open " + path);
  if (::isatty(fd)) {
    termios t{};
    if (::tcgetattr(fd, &t) != 0) {
      const Status st = Errno("tcgetattr " + path);
      ::close(fd);
      return st;
    }
    ::cfmakeraw(&t);
    ::cfsetispeed(&t, B115200);
    ::cfsetospeed(&t, B115200);
    t.c_cflag |= CLOCAL | CREAD;
    t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS);
    if (::tcsetattr(fd, TCSANOW, &t) != 0) {
      const Status st = Errno("tcsetattr " + path);
      ::close(fd);
      return st;
    }
    ::tcflush(fd, TCIFLUSH);  // what the board printed before we came is not a reply
  }
  return SerialConsole(fd, path);
}

SerialConsole::SerialConsole(SerialConsole&& o) noexcept
    : fd_(o.fd_), path_(std::move(o.path_)), pending_(std::move(o.pending_)), skipped_(std::move(o.skipped_)) {
  o.fd_ = -1;
}

SerialConsole& SerialConsole::operator=(SerialConsole&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    path_ = std::move(o.path_);
    pending_ = std::move(o.pending_);
    skipped_ = std::move(o.skipped_);
    o.fd_ = -1;
  }
  return *this;
}

SerialConsole::~SerialConsole() {
  if (fd_ >= 0) ::close(fd_);
}

Result<std::string> SerialConsole::ReadLine(std::chrono::steady_clock::time_point deadline) {
  for (;;) {
    const size_t nl = pending_.find_first_of("\r\n");
    if (nl != std::string::npos) {
      std::string line = pending_.substr(0, nl);
      size_t next = nl + 1;
      while (next < pending_.size() && (pending_[next] == '\n' || pending_[next] == '\r')) ++next;
      pending_.erase(0, next);
      if (line.empty()) continue;
      return line;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return Status(StatusCode::kUnavailable, path_ + ": no reply from the board in time");
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left.count()));
    if (r < 0) {
      if (errno == EINTR) continue;
      return Errno("poll " + path_);
    }
    if (r == 0) continue;  // the deadline check above reports it
    char buf[256];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return Errno("read " + path_);
    }
    if (n == 0) return Status(StatusCode::kUnavailable, path_ + ": closed by the other end");
    pending_.append(buf, static_cast<size_t>(n));
    if (pending_.size() > 4096) pending_.erase(0, pending_.size() - 4096);  // chatter without newlines
  }
}

Result<std::string> SerialConsole::SendLine(const std::string& line, std::chrono::milliseconds timeout) {
  if (line.find_first_of("\r\n") != std::string::npos)
    return Status(StatusCode::kInvalidArgument, "a console command is one line");
  const std::string out = line + "\n";
  size_t sent = 0;
  while (sent < out.size()) {
    const ssize_t n = ::write(fd_, out.data() + sent, out.size() - sent);
    if (n < 0) {
      if (errno == EINTR) continue;
      return Errno("write " + path_);
    }
    sent += static_cast<size_t>(n);
  }
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    Result<std::string> got = ReadLine(deadline);
    if (!got.ok()) return got.status();
    if (StartsWith(*got, "ok") || StartsWith(*got, "error")) return got;
    skipped_.push_back(*got);
  }
}

Result<std::string> SerialConsole::Command(const std::string& line, std::chrono::milliseconds timeout) {
  Result<std::string> got = SendLine(Framed(line), timeout);
  if (!got.ok()) return got.status();
  Result<std::string> body = Unframe(*got);
  if (!body.ok()) return Status(body.status().code(), path_ + ": " + std::string(body.status().message()));
  if (StartsWith(*body, "error")) return Status(StatusCode::kInvalidArgument, "board: " + *body);
  return body;
}

std::string SerialConsole::Framed(const std::string& line) {
  char check[8];
  std::snprintf(check, sizeof check, " *%04X",
                Crc16CcittFalse(reinterpret_cast<const uint8_t*>(line.data()), line.size()));
  return line + check;
}

Result<std::string> SerialConsole::Unframe(const std::string& reply) {
  const size_t n = reply.size();
  if (n < 6 || reply[n - 6] != ' ' || reply[n - 5] != '*') {
    return Status(StatusCode::kDataLoss, "reply without a frame check (a board without the framed console?): " + reply);
  }
  const std::string body = reply.substr(0, n - 6);
  char expect[5];
  std::snprintf(expect, sizeof expect, "%04X",
                Crc16CcittFalse(reinterpret_cast<const uint8_t*>(body.data()), body.size()));
  std::string got = reply.substr(n - 4);
  for (char& c : got) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (got != expect) {
    return Status(StatusCode::kDataLoss, "reply failed its CRC check (" + got + ", computed " + expect +
                                             "): " + reply);
  }
  return body;
}

}  // namespace uwb
