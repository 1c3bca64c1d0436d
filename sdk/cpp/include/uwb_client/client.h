// uwb_client: C++ client of uwbd's public API (proto/uwb/v1, package uwb.v1.api).
//
//   uwb::client::ConnectOptions opt;  // target "127.0.0.1:50051", token from opt.token
//   auto c = uwb::client::Client::Connect(opt);
//   std::vector<uwb::v1::api::Anchor> anchors;
//   grpc::Status st = c->ListAnchors(&anchors);
//   uwb::client::PositionWatch watch(*c, {}, [](const uwb::v1::api::PositionUpdate& u) { ... });
//
// Every call sends "authorization: Bearer <token>" and has a deadline (ConnectOptions::timeout);
// failures are the server's real gRPC status (NOT_FOUND, PERMISSION_DENIED, ...). The typed helpers
// cover the survey; the generated stubs (anchors(), devices(), ...) with NewContext() reach the rest.
// Thread-safety: a Client may be used from several threads at once (gRPC stubs are thread-safe).
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "uwb/v1/anchors.grpc.pb.h"
#include "uwb/v1/calibration.grpc.pb.h"
#include "uwb/v1/firmware.grpc.pb.h"
#include "uwb/v1/config.grpc.pb.h"
#include "uwb/v1/rollouts.grpc.pb.h"
#include "uwb/v1/devices.grpc.pb.h"
#include "uwb/v1/positions.grpc.pb.h"
#include "uwb/v1/sites.grpc.pb.h"
#include "uwb/v1/tokens.grpc.pb.h"

namespace uwb::client {

namespace api = ::uwb::v1::api;

struct ConnectOptions {
  std::string target = "127.0.0.1:50051";  // host:port of uwbd's gRPC listener
  std::string token;                        // bearer token ("uwb_...")
  bool tls = false;                         // TLS (uwbd with api_tls_cert/api_tls_key)
  std::string tls_ca_file;                  // PEM roots for TLS; "" = system roots
  std::string tls_server_name;              // override of the name checked in the certificate
  std::chrono::milliseconds timeout{5000};  // deadline of each unary call
};

class Client {
 public:
  // Creates the channel (connects lazily). Null with *error when a TLS file cannot be read.
  static std::unique_ptr<Client> Connect(const ConnectOptions& options, std::string* error = nullptr);

  // A context with the token and, unless `streaming`, the deadline.
  std::unique_ptr<grpc::ClientContext> NewContext(bool streaming = false) const;

  // Survey helpers.
  grpc::Status ListAnchors(std::vector<api::Anchor>* out);
  grpc::Status GetAnchor(const std::string& id, api::Anchor* out);
  grpc::Status CreateAnchor(const api::Anchor& anchor, api::Anchor* out = nullptr);
  grpc::Status UpdateAnchor(const api::UpdateAnchorRequest& patch, api::Anchor* out = nullptr);
  grpc::Status DeleteAnchor(const std::string& id);
  grpc::Status LatestPositions(std::vector<api::PositionSample>* out);

  api::SitesService::Stub& sites() { return *sites_; }
  api::AnchorsService::Stub& anchors() { return *anchors_; }
  api::DevicesService::Stub& devices() { return *devices_; }
  api::PositionsService::Stub& positions() { return *positions_; }
  api::ConfigService::Stub& config() { return *config_; }
  api::TokensService::Stub& tokens() { return *tokens_; }
  api::CalibrationService::Stub& calibration() { return *calibration_; }
  api::RolloutService::Stub& rollouts() { return *rollouts_; }
  api::FirmwareService::Stub& firmware() { return *firmware_; }
  const ConnectOptions& options() const { return options_; }

 private:
  Client(ConnectOptions options, std::shared_ptr<grpc::Channel> channel);
  ConnectOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<api::SitesService::Stub> sites_;
  std::unique_ptr<api::AnchorsService::Stub> anchors_;
  std::unique_ptr<api::DevicesService::Stub> devices_;
  std::unique_ptr<api::PositionsService::Stub> positions_;
  std::unique_ptr<api::ConfigService::Stub> config_;
  std::unique_ptr<api::TokensService::Stub> tokens_;
  std::unique_ptr<api::CalibrationService::Stub> calibration_;
  std::unique_ptr<api::RolloutService::Stub> rollouts_;
  std::unique_ptr<api::FirmwareService::Stub> firmware_;
};

struct WatchOptions {
  std::vector<uint64_t> tag_ids;                       // empty = every tag
  std::chrono::milliseconds min_backoff{200};          // first reconnect delay
  std::chrono::milliseconds max_backoff{5000};         // doubling up to this
};

// Live positions with automatic reconnect: a background thread keeps a WatchPositions stream open,
// calls `on_update` for each update (on that thread), and after any failure (daemon restart,
// network) reconnects with exponential backoff. UNAUTHENTICATED and PERMISSION_DENIED stop it (a
// retry cannot succeed); `on_status` sees every stream end.
class PositionWatch {
 public:
  PositionWatch(Client& client, WatchOptions options, std::function<void(const api::PositionUpdate&)> on_update,
                std::function<void(const grpc::Status&)> on_status = {});
  ~PositionWatch();  // Stop()
  PositionWatch(const PositionWatch&) = delete;
  PositionWatch& operator=(const PositionWatch&) = delete;

  void Stop();
  bool running() const { return running_.load(); }
  bool connected() const { return connected_.load(); }
  uint64_t received() const { return received_.load(); }
  uint64_t connects() const { return connects_.load(); }  // successful stream starts

 private:
  void Loop();
  Client& client_;
  WatchOptions options_;
  std::function<void(const api::PositionUpdate&)> on_update_;
  std::function<void(const grpc::Status&)> on_status_;
  std::atomic<bool> stop_{false}, running_{true}, connected_{false};
  std::atomic<uint64_t> received_{0}, connects_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  grpc::ClientContext* ctx_ = nullptr;  // current stream, under mu_
  std::thread thread_;
};

}  // namespace uwb::client
