#include "daemon/app/systemd_notify.h"

#include <systemd/sd-daemon.h>

#include <cstdint>
#include <cstdlib>
#include <string>

namespace uwb {

SystemdNotifier::SystemdNotifier() {
  enabled_ = std::getenv("NOTIFY_SOCKET") != nullptr;
  uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
    watchdog_interval_ = std::chrono::microseconds(static_cast<int64_t>(usec / 2));
  }
}

void SystemdNotifier::Send(const std::string& message) const {
  if (enabled_) sd_notify(0, message.c_str());
}

void SystemdNotifier::Ready(std::string_view status) const {
  Send("READY=1\nSTATUS=" + std::string(status));
}

void SystemdNotifier::Status(std::string_view status) const { Send("STATUS=" + std::string(status)); }

void SystemdNotifier::Reloading() const { Send("RELOADING=1\nSTATUS=reloading configuration"); }

void SystemdNotifier::Stopping() const { Send("STOPPING=1\nSTATUS=stopping"); }

void SystemdNotifier::Watchdog() const { Send("WATCHDOG=1"); }

}  // namespace uwb
