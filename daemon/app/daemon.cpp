#include "daemon/app/daemon.h"

#include <spdlog/spdlog.h>

#include <csignal>

#include "daemon/app/logging.h"
#include "daemon/app/state_dir.h"
#include "daemon/store/store.h"
#include "daemon/metrics/process_metrics.h"

#ifndef UWBD_VERSION
#define UWBD_VERSION "0.0.0"
#endif

namespace uwb {
namespace {

double MsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

std::string Endpoint(const std::string& bind, uint16_t port) {
  return (bind.find(':') != std::string::npos ? "[" + bind + "]" : bind) + ":" + std::to_string(port);
}

}  // namespace

Daemon::Daemon(CommandLine cli, Settings settings)
    : cli_(std::move(cli)),
      settings_(std::move(settings)),
      signals_(io_, SIGTERM, SIGINT, SIGHUP),
      watchdog_timer_(io_),
      hub_(&metrics_),
      start_time_(std::chrono::steady_clock::now()) {
  RegisterProcessMetrics(&metrics_, UWBD_VERSION, start_time_, std::chrono::system_clock::now());
  auto& reloads = metrics_.AddCounterFamily("uwbd_config_reloads_total", "Config reloads (SIGHUP) by result.",
                                            {"result"});
  reloads_ok_ = &reloads.WithLabels({"ok"});
  reloads_failed_ = &reloads.WithLabels({"error"});
  metrics_.AddGaugeCallback("uwbd_ready", "1 once uwbd is ready (listeners up), else 0.",
                            [this] { return ready_.load() ? 1.0 : 0.0; });
  context_ = std::make_unique<DaemonContext>(DaemonContext{
      io_, settings_, metrics_, hub_, routes_, gateway_key_,
      [this](std::string name, std::function<void()> hook) { AddShutdownHook(std::move(name), std::move(hook)); },
      [this](std::string key, std::function<std::string()> json) {
        health_sections_.emplace_back(std::move(key), std::move(json));
      }});
  AddBuiltinRoutes();
}

Daemon::~Daemon() = default;

void Daemon::AddComponent(std::unique_ptr<Component> component) { components_.push_back(std::move(component)); }

void Daemon::AddShutdownHook(std::string name, std::function<void()> hook) {
  shutdown_hooks_.emplace_back(std::move(name), std::move(hook));
}

void Daemon::AddBuiltinRoutes() {
  routes_.Add(HttpVerb::get, "/healthz", [this](const HttpRequest& req, const RouteParams&) {
    std::string sections;
    for (const auto& [key, json] : health_sections_) sections += ",\"" + key + "\":" + json();
    switch (phase_.load()) {
      case Phase::kRunning: return JsonResponse(req, HttpStatus::ok, "{\"status\":\"ok\"" + sections + "}");
      case Phase::kStarting:
        return JsonResponse(req, HttpStatus::service_unavailable, "{\"status\":\"starting\"" + sections + "}");
      case Phase::kStopping: break;
    }
    return JsonResponse(req, HttpStatus::service_unavailable, "{\"status\":\"stopping\"" + sections + "}");
  });
  routes_.Add(HttpVerb::get, "/metrics", [this](const HttpRequest& req, const RouteParams&) {
    HttpResponse res(HttpStatus::ok, req.version());
    res.set(boost::beast::http::field::content_type, std::string(MetricsRegistry::kContentType));
    res.keep_alive(req.keep_alive());
    res.body() = metrics_.RenderPrometheus();
    res.prepare_payload();
    return res;
  });
}

Status Daemon::StartUp() {
  std::string warning;
  if (Status dir = EnsureStateDir(settings_.state_dir, &warning); !dir.ok()) return dir;
  if (!warning.empty()) spdlog::warn("{}", warning);
  GatewayKeyPolicy key_policy;
  key_policy.allow_new_key = cli_.new_gateway_key;
  key_policy.count_approved_boards = [db = settings_.state_dir + "/" + kStoreFileName] {
    return Store::CountApprovedDevices(db);
  };
  GatewayKeyOutcome key_outcome;
  if (Status key = LoadOrCreateGatewayKey(settings_.state_dir, key_policy, &gateway_key_, &key_outcome); !key.ok()) {
    return key;
  }
  for (const std::string& w : key_outcome.warnings) spdlog::warn("{}", w);
  if (cli_.new_gateway_key && !key_outcome.created) {
    spdlog::warn("--new-gateway-key ignored: {}/gateway.key exists and is kept", settings_.state_dir);
  }
  spdlog::info("gateway key {} ({}), public key in {}/gateway.pub",
               std::string(FingerprintOf(gateway_key_.public_key).data()), key_outcome.created ? "created" : "loaded",
               settings_.state_dir);
  notifier_.Status("starting components");
  for (; started_ < components_.size(); ++started_) {
    Component& c = *components_[started_];
    const auto t0 = std::chrono::steady_clock::now();
    if (Status st = c.Start(*context_); !st.ok()) return Status(st.code(), std::string(c.name()) + ": " + st.message());
    spdlog::info("started {} in {:.1f} ms", c.name(), MsSince(t0));
  }
  if (!settings_.web_root.empty()) {
    StaticFilesOptions web_options;
    web_options.root = settings_.web_root;
    std::string warning;
    Result<std::unique_ptr<StaticFiles>> web = StaticFiles::Open(web_options, &warning);
    if (!warning.empty()) spdlog::warn("{}", warning);
    if (web.ok()) {
      web_ = std::move(web).value();
      routes_.SetFallback([web = web_.get()](const HttpRequest& req, const RouteParams&) { return web->Serve(req); });
      spdlog::info("web UI: static files from {}", web_->root());
    } else {
      // The API is the product; a missing dashboard must not take the site down.
      spdlog::warn("web UI disabled: {} (the API and the boards are unaffected)", web.status().message());
    }
  }
  HttpServerOptions http_options;
  http_options.bind_address = ApiBindAddress(settings_);
  http_options.port = settings_.http_port;
  http_options.tls_cert_file = settings_.http_tls_cert;
  http_options.tls_key_file = settings_.http_tls_key;
  http_options.max_connections = settings_.http_max_connections;
  http_options.max_connections_per_source = settings_.http_max_connections_per_source;
  http_options.header_timeout = std::chrono::milliseconds(settings_.http_header_timeout_ms);
  http_ = std::make_unique<HttpServer>(io_, &routes_, http_options);
  if (Status st = http_->Start(); !st.ok()) return Status(st.code(), std::string("http: ") + st.message());
  spdlog::info("{} listening on {}", http_->tls() ? "https" : "http",
               Endpoint(http_options.bind_address, http_->port()));
  if (!http_->tls() && !IsLoopbackAddress(http_options.bind_address)) {
    spdlog::warn("http port {} is reachable beyond this machine without TLS: bearer tokens and API data travel "
                 "in clear text; set http_tls_cert and http_tls_key, or api_bind = \"127.0.0.1\"",
                 Endpoint(http_options.bind_address, http_->port()));
  }
  return Status::Ok();
}

int Daemon::Run() {
  spdlog::info("uwbd {} starting (state dir {}, config {})", UWBD_VERSION, settings_.state_dir,
               cli_.config_file.empty() ? "none" : cli_.config_file);
  WaitSignals();
  if (const Status started = StartUp(); !started.ok()) {
    spdlog::critical("start-up failed: {}", started.message());
    notifier_.Status(std::string("start-up failed: ") + started.message());
    phase_ = Phase::kStopping;
    Shutdown();
    return 1;
  }
  phase_ = Phase::kRunning;
  ready_ = true;
  const std::string status = "ready: http " + Endpoint(ApiBindAddress(settings_), http_->port());
  notifier_.Ready(status);
  spdlog::info("ready in {:.1f} ms", MsSince(start_time_));
  ArmWatchdog();
  io_.run();
  return 0;
}

void Daemon::WaitSignals() {
  signals_.async_wait([this](const boost::system::error_code& ec, int sig) {
    if (ec) return;
    if (sig == SIGHUP) {
      if (phase_.load() == Phase::kRunning) Reload();
      WaitSignals();
      return;
    }
    spdlog::info("received {}, stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
    Shutdown();
  });
}

void Daemon::RequestStop() {
  boost::asio::post(io_, [this] {
    if (phase_.load() != Phase::kStopping) Shutdown();
  });
}

void Daemon::ArmWatchdog() {
  const auto interval = notifier_.watchdog_interval();
  if (interval.count() <= 0) return;
  notifier_.Watchdog();
  watchdog_timer_.expires_after(interval);
  watchdog_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec && phase_.load() == Phase::kRunning) ArmWatchdog();
  });
}

void Daemon::Reload() {
  notifier_.Reloading();
  Settings loaded;
  if (const Status st = LoadSettings(cli_, &loaded); !st.ok()) {
    reloads_failed_->Increment();
    spdlog::error("reload failed, keeping the running configuration: {}", st.message());
    notifier_.Ready("ready (last reload failed)");
    return;
  }
  const std::vector<SettingChange> changes = DiffSettings(settings_, loaded);
  if (changes.empty()) spdlog::info("reload: configuration unchanged");
  for (const auto& c : changes) {
    if (c.live) spdlog::info("reload: {} changed {} -> {}", c.key, c.old_value, c.new_value);
    else spdlog::warn("reload: {} changed {} -> {} (needs a restart; keeping {})", c.key, c.old_value, c.new_value,
                      c.old_value);
  }
  settings_ = ApplyLiveSettings(settings_, loaded);
  SetLogLevel(settings_.log_level);
  for (size_t i = 0; i < started_; ++i) components_[i]->Reload(settings_, changes);
  reloads_ok_->Increment();
  spdlog::info("reload done ({} change{})", changes.size(), changes.size() == 1 ? "" : "s");
  notifier_.Ready("ready: http " + Endpoint(ApiBindAddress(settings_), http_ ? http_->port() : 0));
}

void Daemon::Shutdown() {
  const auto t0 = std::chrono::steady_clock::now();
  phase_ = Phase::kStopping;
  ready_ = false;
  notifier_.Stopping();
  watchdog_timer_.cancel();
  boost::system::error_code ignored;
  signals_.cancel(ignored);
  if (http_) http_->Stop();
  while (started_ > 0) {
    Component& c = *components_[--started_];
    const auto tc = std::chrono::steady_clock::now();
    c.Stop();
    spdlog::info("stopped {} in {:.1f} ms", c.name(), MsSince(tc));
  }
  for (auto it = shutdown_hooks_.rbegin(); it != shutdown_hooks_.rend(); ++it) {
    const auto th = std::chrono::steady_clock::now();
    it->second();
    spdlog::info("shutdown hook {} ran in {:.1f} ms", it->first, MsSince(th));
  }
  const double total = MsSince(t0);
  if (total > 2000) spdlog::warn("shutdown took {:.0f} ms, over the 2 s budget", total);
  spdlog::info("stopped in {:.1f} ms", total);
  spdlog::default_logger()->flush();
  io_.stop();
}

}  // namespace uwb
