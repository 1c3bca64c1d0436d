// SystemdNotifier: sd_notify(3) messages to the service manager (Type=notify): READY=1, STATUS=,
// RELOADING=1, STOPPING=1 and WATCHDOG=1. Without NOTIFY_SOCKET (not under systemd) every call is a
// no-op. The watchdog interval is half of WATCHDOG_USEC (sd_watchdog_enabled), 0 when disabled.
// Thread-safety: safe from any thread (sd_notify is).
#pragma once

#include <chrono>
#include <string_view>

namespace uwb {

class SystemdNotifier {
 public:
  // Reads NOTIFY_SOCKET / WATCHDOG_USEC / WATCHDOG_PID from the environment once.
  SystemdNotifier();

  bool enabled() const { return enabled_; }
  // Half of WATCHDOG_USEC; zero when the watchdog is off.
  std::chrono::microseconds watchdog_interval() const { return watchdog_interval_; }

  void Ready(std::string_view status) const;
  void Status(std::string_view status) const;
  void Reloading() const;
  void Stopping() const;
  void Watchdog() const;

 private:
  void Send(const std::string& message) const;
  bool enabled_ = false;
  std::chrono::microseconds watchdog_interval_{0};
};

}  // namespace uwb
