// Test support shared by the process-level tests (tests/api, tests/daemon, ...): free loopback
// ports, a child process with its stdout+stderr captured, and a temporary directory.
// Test-only; every call blocks the calling thread. Not thread-safe: one thread per object.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace uwb::testing {

using Clock = std::chrono::steady_clock;

// Runs `binary args` through the shell with stderr joined to stdout, appends what it printed to
// `*out` and returns its exit code (-1 if it did not exit normally).
inline int RunCapture(const std::string& binary, const std::string& args, std::string* out) {
  const std::string cmd = binary + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out->append(buf, n);
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// A port that was free on 127.0.0.1 a moment ago (SOCK_STREAM or SOCK_DGRAM).
inline uint16_t FreePort(int type) {
  const int fd = ::socket(AF_INET, type, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

// A directory under /tmp, removed with everything in it at destruction.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "uwb_test") {
    std::string tmpl = "/tmp/" + prefix + "_XXXXXX";
    EXPECT_NE(::mkdtemp(tmpl.data()), nullptr) << tmpl;
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// A child process (execv of `bin` with `args`) with stdout+stderr captured. The systemd variables
// of the test's own environment are removed, then `env` is set. Killed (SIGKILL) at destruction
// if still running.
class ChildProcess {
 public:
  ChildProcess(const std::string& bin, const std::vector<std::string>& args,
               const std::map<std::string, std::string>& env = {}) {
    int fds[2];
    EXPECT_EQ(::pipe2(fds, O_CLOEXEC), 0);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fds[1], 1);
      ::dup2(fds[1], 2);
      for (const char* v : {"NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID", "JOURNAL_STREAM"}) ::unsetenv(v);
      for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
      std::vector<std::string> copy = args;
      std::string b = bin;
      std::vector<char*> argv{b.data()};
      for (auto& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(b.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    fd_ = fds[0];
  }
  ~ChildProcess() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    ::close(fd_);
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool exited() const { return exited_; }
  void Signal(int sig) { ::kill(pid_, sig); }

  // Reads output until it contains `needle`, the timeout passes or the output ends.
  bool WaitForOutput(const std::string& needle, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (out_.find(needle) == std::string::npos) {
      if (Clock::now() >= deadline || eof_) return out_.find(needle) != std::string::npos;
      ReadSome(50);
    }
    return true;
  }

  // Waits for exit: the exit code, 128+N when killed by signal N, -1 on timeout.
  int WaitExit(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        while (ReadSome(0)) {
        }
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      ReadSome(5);
    }
    return -1;
  }

  // Signal then WaitExit.
  int Stop(int sig = SIGTERM, std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    Signal(sig);
    return WaitExit(timeout);
  }

  // Everything written so far.
  const std::string& output() {
    while (ReadSome(0)) {
    }
    return out_;
  }

 private:
  bool ReadSome(int wait_ms) {
    if (eof_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(wait_ms));
      return false;
    }
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, wait_ms) <= 0) return false;
    char buf[4096];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n <= 0) {
      eof_ = true;
      return false;
    }
    out_.append(buf, static_cast<size_t>(n));
    return true;
  }

  pid_t pid_ = -1;
  int fd_ = -1;
  bool exited_ = false, eof_ = false;
  std::string out_;
};

// Polls `pred` every 20 ms until it holds or `limit` passes; returns its last value. The limit
// bounds a failure; it is not a speed requirement.
template <typename Pred>
bool WaitUntil(Pred pred, std::chrono::milliseconds limit) {
  const auto deadline = Clock::now() + limit;
  while (!pred()) {
    if (Clock::now() >= deadline) return pred();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

}  // namespace uwb::testing
