// Component: a part of uwbd that the Daemon starts, reloads and stops (UDP ingest, enrollment,
// server estimation, config push, gRPC API, history writer, ...), and the DaemonContext it gets.
//
// Life cycle, all on the io_context thread (the main thread):
//   Start()  in registration order, after the state dir, key pair, metrics and hub exist and before
//            the HTTP listener opens and READY=1 is sent. Register metrics, HTTP routes and hub
//            subscriptions here; bind sockets; start own threads. A failed Status (its message
//            naming what and where) aborts start-up: the components already started are
//            stopped, exit code 1.
//   Reload() after SIGHUP, with the new effective settings (live settings changed, the others as
//            before) and the list of what changed in the file/flags.
//   Stop()   in reverse order at SIGTERM/SIGINT: stop accepting work, flush everything durable, join
//            own threads. The whole shutdown has a 2 s budget, so a Stop() should take well under
//            that; the Daemon logs how long each took.
// Ownership: the Daemon owns components; the context's references are valid from Start() until
// after Stop() returns.
#pragma once

#include <boost/asio/io_context.hpp>
#include <functional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/protocol/session_keys.h"
#include "daemon/app/settings.h"

namespace uwb {

class HttpRouter;
class MetricsRegistry;
class PositionHub;

struct DaemonContext {
  boost::asio::io_context& io;
  // Current effective settings; changes only at Reload. Read it on the io thread; a component's own
  // threads get copies from Start()/Reload().
  const Settings& settings;
  MetricsRegistry& metrics;
  PositionHub& hub;
  HttpRouter& http_routes;           // add routes in Start() only
  const KeyPair& gateway_key;        // long-term X25519 pair (crypto_kx server side)
  // Run `hook` at shutdown, after every component's Stop(), in reverse order of registration.
  std::function<void(std::string name, std::function<void()> hook)> add_shutdown_hook;
  // Adds "key": <json()> to every GET /healthz answer (json() runs on the io thread and returns one
  // JSON value, e.g. an object naming a connection's state). Informational: it does not change the
  // status code. Call in Start() only.
  std::function<void(std::string key, std::function<std::string()> json)> add_health_section;
};

class Component {
 public:
  virtual ~Component() = default;
  // Short name for logs, e.g. "ingest".
  virtual const char* name() const = 0;
  virtual Status Start(DaemonContext& ctx) = 0;
  virtual void Reload(const Settings& settings, const std::vector<SettingChange>& changes) {
    (void)settings;
    (void)changes;
  }
  virtual void Stop() = 0;
};

}  // namespace uwb
