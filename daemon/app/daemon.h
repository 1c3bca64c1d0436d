// Daemon: the process shell of uwbd. Owns the io_context, the settings, the metrics registry, the
// position hub, the HTTP server and route table, the gateway key pair and the components.
//
// Run(): state dir (0700) -> gateway key pair -> process metrics -> components Start() -> HTTP
// listener on settings.bind:http_port -> sd_notify READY=1 (and /healthz turns 200) -> event loop.
// SIGHUP reloads the config file (live settings applied, the rest logged as needing a restart),
// SIGTERM/SIGINT stop: HTTP listener closed, components Stop() in reverse, shutdown hooks in
// reverse, logs flushed; Run() returns 0.
// Built-in routes: GET /healthz ({"status":"ok"} 200 when ready, 503 "starting"/"stopping"
// otherwise, plus one member per component health section, e.g. "mqtt":{"state":...}) and GET /metrics (Prometheus text format). With settings.web_root set, the web UI's
// static files are served at `/` for every path no route claims (StaticFiles, the router fallback);
// a web_root that is not a readable directory fails start-up.
// Thread-safety: construct, AddComponent and Run from the main thread; RequestStop from any thread.
#pragma once

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "daemon/app/component.h"
#include "daemon/app/settings.h"
#include "daemon/app/systemd_notify.h"
#include "daemon/http/http_router.h"
#include "daemon/http/http_server.h"
#include "daemon/http/static_files.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {

class Daemon {
 public:
  // `cli` is kept to re-read the same file and flags at reload; `settings` is LoadSettings(cli).
  Daemon(CommandLine cli, Settings settings);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Before Run(). Started in the order added.
  void AddComponent(std::unique_ptr<Component> component);
  void AddShutdownHook(std::string name, std::function<void()> hook);

  // Blocks until stopped. 0 after a clean stop, 1 when start-up failed.
  int Run();
  // Starts the shutdown sequence (as SIGTERM does). Thread-safe.
  void RequestStop();

  const Settings& settings() const { return settings_; }
  MetricsRegistry& metrics() { return metrics_; }
  PositionHub& hub() { return hub_; }
  boost::asio::io_context& io() { return io_; }
  bool ready() const { return ready_.load(); }
  // Bound HTTP port (after start-up).
  uint16_t http_port() const { return http_ ? http_->port() : 0; }

 private:
  // Everything before READY=1; the first failure, prefixed with the component that failed.
  Status StartUp();
  void Reload();
  void Shutdown();
  void WaitSignals();
  void ArmWatchdog();
  void AddBuiltinRoutes();

  enum class Phase { kStarting, kRunning, kStopping };

  CommandLine cli_;
  Settings settings_;
  boost::asio::io_context io_;
  boost::asio::signal_set signals_;
  boost::asio::steady_timer watchdog_timer_;
  SystemdNotifier notifier_;
  MetricsRegistry metrics_;
  PositionHub hub_;
  HttpRouter routes_;
  std::unique_ptr<HttpServer> http_;
  std::unique_ptr<StaticFiles> web_;  // set when settings.web_root is
  KeyPair gateway_key_;
  std::unique_ptr<DaemonContext> context_;
  std::vector<std::unique_ptr<Component>> components_;
  size_t started_ = 0;  // components_[0, started_) are running
  std::vector<std::pair<std::string, std::function<void()>>> shutdown_hooks_;
  std::vector<std::pair<std::string, std::function<std::string()>>> health_sections_;  // io thread only
  std::atomic<bool> ready_{false};
  std::atomic<Phase> phase_{Phase::kStarting};
  std::chrono::steady_clock::time_point start_time_;
  Counter* reloads_ok_ = nullptr;
  Counter* reloads_failed_ = nullptr;
};

}  // namespace uwb
