#include "daemon/api/api_component.h"

#include "daemon/omlox/omlox_service.h"

#include <fcntl.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <sodium.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include "daemon/api/api_services.h"
#include "daemon/api/board_id.h"
#include "daemon/api/firmware_upload_route.h"
#include "daemon/api/rest_gateway.h"
#include "daemon/api/token_auth.h"
#include "daemon/api/token_use.h"
#include "daemon/http/http_router.h"

namespace uwb {

struct ApiServices {
  explicit ApiServices(const ApiDeps& d)
      : sites(d), anchors(d), devices(d), positions(d), config(d), tokens(d), calibration(d), rollouts(d),
        firmware(d) {}
  SitesServiceImpl sites;
  AnchorsServiceImpl anchors;
  DevicesServiceImpl devices;
  PositionsServiceImpl positions;
  ConfigServiceImpl config;
  TokensServiceImpl tokens;
  CalibrationServiceImpl calibration;
  RolloutServiceImpl rollouts;
  FirmwareServiceImpl firmware;
};

namespace {

class FunctionStoreRunner final : public StoreRunner {
 public:
  explicit FunctionStoreRunner(std::function<void(std::function<void(Store&)>)> post) : post_(std::move(post)) {}
  void Post(std::function<void(Store&)> work) override { post_(std::move(work)); }

 private:
  std::function<void(std::function<void(Store&)>)> post_;
};

Result<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(StatusCode::kNotFound, "cannot read " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string Endpoint(const std::string& bind, uint16_t port) {
  return (bind.find(':') != std::string::npos ? "[" + bind + "]" : bind) + ":" + std::to_string(port);
}

}  // namespace

ApiComponent::ApiComponent(ApiBackend backend) : backend_(std::move(backend)) {}
ApiComponent::~ApiComponent() { Stop(); }

Status ApiComponent::BootstrapTokens(const std::string& state_dir) {
  auto listed = RunOnStore<Result<std::vector<ApiTokenRecord>>>(*store_ptr_, std::chrono::seconds(10),
                                                                [](Store& s) { return s.ListApiTokens(); });
  if (!listed) return Status(StatusCode::kUnavailable, "store did not answer");
  if (!listed->ok()) return Status(listed->status().code(), "tokens: " + listed->status().ToString());
  tokens_->Load(listed->value());
  if (!listed->value().empty()) {
    spdlog::info("api: {} access token{} loaded", listed->value().size(), listed->value().size() == 1 ? "" : "s");
    return Status::Ok();
  }
  NewToken admin = GenerateToken("initial admin", ApiRole::kAdmin, "uwbd first start", NowMs());
  const std::string path = state_dir + "/admin.token";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0 || ::fchmod(fd, 0600) != 0) {
    if (fd >= 0) ::close(fd);
    return Status(StatusCode::kUnavailable, "cannot write " + path);
  }
  const std::string line = admin.secret + "\n";
  const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!written) return Status(StatusCode::kUnavailable, "cannot write " + path);
  const ApiTokenRecord rec = admin.record;
  auto added = RunOnStore<Status>(*store_ptr_, std::chrono::seconds(10), [rec](Store& s) { return s.AddApiToken(rec); });
  if (!added || !added->ok()) {
    return Status(added ? added->code() : StatusCode::kUnavailable,
                  "storing the admin token: " + (added ? added->ToString() : std::string("store did not answer")));
  }
  tokens_->Add(rec);
  spdlog::warn("api: created the initial admin token {} in {} (mode 0600); use it to create other tokens",
               rec.id, path);
  return Status::Ok();
}

Status ApiComponent::Start(DaemonContext& ctx) {
  const Settings& settings = ctx.settings;
  if (sodium_init() < 0) return Status(StatusCode::kInternal, "libsodium init failed");
  if (backend_.post_to_store) {
    store_ = std::make_unique<FunctionStoreRunner>(backend_.post_to_store);
  } else {
    Result<std::unique_ptr<OwnedStoreRunner>> opened = OwnedStoreRunner::Open(settings.state_dir + "/uwbd.db");
    if (!opened.ok()) return opened.status();
    store_ = std::move(opened).value();
  }
  store_ptr_ = store_.get();
  tokens_ = std::make_unique<TokenRegistry>();
  if (Status tokens = BootstrapTokens(settings.state_dir); !tokens.ok()) return tokens;
  token_uses_ = std::make_unique<TokenUseRecorder>(store_ptr_, NowMs);
  token_use_timer_ = std::make_unique<boost::asio::steady_timer>(ctx.io);
  ArmTokenUseFlush();

  ApiDeps deps;
  deps.store = store_ptr_;
  deps.gateway = backend_.gateway ? backend_.gateway() : nullptr;
  deps.tokens = tokens_.get();
  deps.token_uses = token_uses_.get();
  deps.hub = &ctx.hub;
  deps.rollouts = backend_.rollouts ? backend_.rollouts() : nullptr;
  deps.firmware = backend_.firmware ? backend_.firmware() : nullptr;
  deps.device_ota = backend_.device_ota ? backend_.device_ota() : nullptr;
  services_ = std::make_unique<ApiServices>(deps);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
  if (!settings.api_tls_cert.empty() || !settings.api_tls_key.empty()) {
    grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
    Result<std::string> key = ReadFile(settings.api_tls_key);
    if (!key.ok()) return Status(key.status().code(), std::string("api tls: ") + key.status().message());
    Result<std::string> cert = ReadFile(settings.api_tls_cert);
    if (!cert.ok()) return Status(cert.status().code(), std::string("api tls: ") + cert.status().message());
    pair.private_key = std::move(key).value();
    pair.cert_chain = std::move(cert).value();
    grpc::SslServerCredentialsOptions opts;
    opts.pem_key_cert_pairs.push_back(std::move(pair));
    creds = grpc::SslServerCredentials(opts);
  }
  int port = 0;
  const std::string& bind = ApiBindAddress(settings);
  builder.AddListeningPort(Endpoint(bind, settings.grpc_port), creds, &port);
  builder.RegisterService(&services_->sites);
  builder.RegisterService(&services_->anchors);
  builder.RegisterService(&services_->devices);
  builder.RegisterService(&services_->positions);
  builder.RegisterService(&services_->config);
  builder.RegisterService(&services_->tokens);
  builder.RegisterService(&services_->calibration);
  builder.RegisterService(&services_->rollouts);
  builder.RegisterService(&services_->firmware);
  server_ = builder.BuildAndStart();
  if (!server_ || port == 0) {
    server_.reset();
    return Status(StatusCode::kUnavailable, "grpc: cannot listen on " + Endpoint(bind, settings.grpc_port));
  }
  grpc_port_ = static_cast<uint16_t>(port);
  if (auto* health = server_->GetHealthCheckService()) health->SetServingStatus(true);
  spdlog::info("grpc listening on {}{}", Endpoint(bind, grpc_port_), settings.api_tls_cert.empty() ? "" : " (TLS)");
  if (settings.api_tls_cert.empty() && !IsLoopbackAddress(bind)) {
    spdlog::warn("grpc port {} is reachable beyond this machine without TLS: bearer tokens and API data travel "
                 "in clear text; set api_tls_cert and api_tls_key, or api_bind = \"127.0.0.1\"",
                 Endpoint(bind, grpc_port_));
  }

  // REST/JSON + WebSocket from the services' http annotations, over an in-process channel.
  // The REST deadline exceeds the services' store/gateway timeout, so that a backend that does not
  // answer gives their UNAVAILABLE (503), not DEADLINE_EXCEEDED from the in-process call.
  rest_ = std::make_unique<RestGateway>(server_->InProcessChannel(grpc::ChannelArguments()),
                                        deps.timeout + std::chrono::seconds(2));
  std::vector<const google::protobuf::ServiceDescriptor*> descriptors;
  for (const char* name : {api::SitesService::service_full_name(), api::AnchorsService::service_full_name(),
                           api::DevicesService::service_full_name(), api::PositionsService::service_full_name(),
                           api::ConfigService::service_full_name(), api::TokensService::service_full_name(),
                           api::CalibrationService::service_full_name(), api::RolloutService::service_full_name(),
                           api::FirmwareService::service_full_name()}) {
    const auto* d = google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(name);
    if (d == nullptr) return Status(StatusCode::kInternal, std::string("no descriptor for ") + name);
    descriptors.push_back(d);
  }
  std::vector<std::string> skipped;
  if (Status st = rest_->Register(descriptors, &ctx.http_routes, &skipped); !st.ok()) {
    return Status(st.code(), std::string("rest mapping: ") + st.message());
  }
  try {
    AddFirmwareUploadRoute(deps, &ctx.http_routes);  // POST /v1/firmware, streamed (not an annotation)
  } catch (const std::invalid_argument& e) {
    return Status(StatusCode::kInternal, std::string("firmware upload route: ") + e.what());
  }
  for (const auto& s : skipped) spdlog::warn("api: route {} already registered by another component; kept theirs", s);
  spdlog::info("api: {} REST routes from the http annotations", rest_->route_count());
  omlox_ = std::make_unique<OmloxService>(ctx.io, &ctx.hub, settings.site_id, [tokens = tokens_.get()](std::string_view t) {
    return tokens->Verify(t).has_value();
  });
  try {
    omlox_->Register(&ctx.http_routes);
  } catch (const std::invalid_argument& e) {
    return Status(StatusCode::kInternal, std::string("omlox routes: ") + e.what());
  }
  try {
    // Board ids described as the JSON mapping prints them (board_id.h), not as protoc-gen-swagger's uint64.
    auto openapi = std::make_shared<const std::string>(BoardIdOpenApi(kOpenApiJson));
    ctx.http_routes.Add(HttpVerb::get, "/openapi.json", [openapi](const HttpRequest& req, const RouteParams&) {
      return JsonResponse(req, HttpStatus::ok, *openapi);
    });
  } catch (const std::invalid_argument&) {
    spdlog::warn("api: /openapi.json already registered");
  }
  return Status::Ok();
}

void ApiComponent::ArmTokenUseFlush() {
  token_use_timer_->expires_after(std::chrono::seconds(5));
  token_use_timer_->async_wait([this](const boost::system::error_code& ec) {
    if (ec) return;  // cancelled: Stop()
    token_uses_->FlushIfDue();
    ArmTokenUseFlush();
  });
}

void ApiComponent::Stop() {
  if (token_use_timer_) token_use_timer_->cancel();
  if (omlox_) omlox_->Stop();
  if (rest_) rest_->CloseStreams();
  if (services_) {
    services_->positions.Shutdown();
    services_->rollouts.Shutdown();
  }
  if (server_) {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(500));
    server_->Wait();
    server_.reset();
  }
  rest_.reset();
  services_.reset();
  // No call runs any more: the pending last-use times go to the store thread before it drains.
  if (token_uses_) token_uses_->Flush();
  token_uses_.reset();
  token_use_timer_.reset();
  store_.reset();
  store_ptr_ = nullptr;
}

}  // namespace uwb
