// ApiComponent: uwbd's public API (issue 5) — the gRPC server on settings.bind:grpc_port (with
// server reflection and the standard grpc.health.v1 service), the REST/JSON + WebSocket mapping
// on the HTTP port (rest_gateway.h), GET /openapi.json (generated from the protos at build time),
// and bearer-token access control (token_auth.h).
//
// Start(): store access (ApiBackend::store, else its own Store at <state-dir>/uwbd.db), tokens
// loaded; with no token at all it creates an admin token, writes it to <state-dir>/admin.token
// (mode 0600) and logs where it is. Tokens' last use is written at most once a minute
// (token_use.h): a timer on the daemon's io_context checks every 5 s, Stop() writes what is pending. TLS: with settings api_tls_cert and api_tls_key (PEM files) the
// gRPC port serves TLS only. /healthz and /metrics stay unauthenticated (daemon.h). The omlox
// location output (daemon/omlox/omlox_service.h) shares the tokens.
// Ownership: the backend's pointees must outlive the component. Thread-safety: as Component.
#pragma once

#include <boost/asio/steady_timer.hpp>
#include <functional>
#include <memory>
#include <string>

#include "daemon/app/component.h"
#include "daemon/api/store_runner.h"
#include "daemon/devices/gateway_control.h"

namespace grpc {
class Server;
}

namespace uwb {

class DeviceOtaTable;
class FirmwareRepository;
class OmloxService;
class RestGateway;
class TokenRegistry;
class TokenUseRecorder;
class PositionsServiceImpl;
struct ApiServices;
class RolloutEngine;

// Where the API reaches the gateway core; evaluated at Start() (after the gateway started).
struct ApiBackend {
  // Posts store work to the thread owning the Store; empty: the component opens its own Store.
  std::function<void(std::function<void(Store&)>)> post_to_store;
  // The gateway's control API; empty or null: board-affecting edits go to the store only.
  std::function<GatewayControl*()> gateway;
  // The rollout engine (issue 14), running on the store thread above; empty or null: the
  // RolloutService answers UNAVAILABLE.
  std::function<RolloutEngine*()> rollouts;
  // The gateway's firmware repository (issue 14); empty or null: FirmwareService is UNAVAILABLE.
  std::function<FirmwareRepository*()> firmware;
  // Each board's latest OtaStatus (issues 14, 16), kept on the store thread above; empty or null:
  // devices are listed without ota.
  std::function<const DeviceOtaTable*()> device_ota;
};

class ApiComponent final : public Component {
 public:
  explicit ApiComponent(ApiBackend backend = {});
  ~ApiComponent() override;
  const char* name() const override { return "api"; }
  Status Start(DaemonContext& ctx) override;
  void Stop() override;

  uint16_t grpc_port() const { return grpc_port_; }

 private:
  Status BootstrapTokens(const std::string& state_dir);
  void ArmTokenUseFlush();

  ApiBackend backend_;
  std::unique_ptr<StoreRunner> store_;
  StoreRunner* store_ptr_ = nullptr;
  std::unique_ptr<TokenRegistry> tokens_;
  std::unique_ptr<TokenUseRecorder> token_uses_;   // last_used_ms, batched (token_use.h)
  std::unique_ptr<boost::asio::steady_timer> token_use_timer_;  // on the daemon's io thread
  std::unique_ptr<ApiServices> services_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<RestGateway> rest_;
  std::unique_ptr<OmloxService> omlox_;   // /v2/providers/..., /v2/ws/socket (docs/omlox.md)
  uint16_t grpc_port_ = 0;
};

// The OpenAPI (swagger 2.0) description generated from proto/uwb/v1 at build time.
extern const char* const kOpenApiJson;

}  // namespace uwb
