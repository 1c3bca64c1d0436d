#include "uwb_client/client.h"

#include <fstream>
#include <sstream>

namespace uwb::client {

std::unique_ptr<Client> Client::Connect(const ConnectOptions& options, std::string* error) {
  std::shared_ptr<grpc::ChannelCredentials> creds = grpc::InsecureChannelCredentials();
  grpc::ChannelArguments args;
  if (options.tls) {
    grpc::SslCredentialsOptions ssl;
    if (!options.tls_ca_file.empty()) {
      std::ifstream in(options.tls_ca_file);
      if (!in) {
        if (error) *error = "cannot read " + options.tls_ca_file;
        return nullptr;
      }
      std::ostringstream ss;
      ss << in.rdbuf();
      ssl.pem_root_certs = ss.str();
    }
    creds = grpc::SslCredentials(ssl);
    if (!options.tls_server_name.empty()) args.SetSslTargetNameOverride(options.tls_server_name);
  }
  // Reconnect quickly after a daemon restart.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 200);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
  return std::unique_ptr<Client>(new Client(options, grpc::CreateCustomChannel(options.target, creds, args)));
}

Client::Client(ConnectOptions options, std::shared_ptr<grpc::Channel> channel)
    : options_(std::move(options)),
      channel_(std::move(channel)),
      sites_(api::SitesService::NewStub(channel_)),
      anchors_(api::AnchorsService::NewStub(channel_)),
      devices_(api::DevicesService::NewStub(channel_)),
      positions_(api::PositionsService::NewStub(channel_)),
      config_(api::ConfigService::NewStub(channel_)),
      tokens_(api::TokensService::NewStub(channel_)),
      calibration_(api::CalibrationService::NewStub(channel_)),
      rollouts_(api::RolloutService::NewStub(channel_)),
      firmware_(api::FirmwareService::NewStub(channel_)) {}

std::unique_ptr<grpc::ClientContext> Client::NewContext(bool streaming) const {
  auto ctx = std::make_unique<grpc::ClientContext>();
  if (!options_.token.empty()) ctx->AddMetadata("authorization", "Bearer " + options_.token);
  if (!streaming) ctx->set_deadline(std::chrono::system_clock::now() + options_.timeout);
  return ctx;
}

grpc::Status Client::ListAnchors(std::vector<api::Anchor>* out) {
  auto ctx = NewContext();
  api::ListAnchorsResponse res;
  grpc::Status st = anchors_->ListAnchors(ctx.get(), api::ListAnchorsRequest(), &res);
  if (st.ok()) out->assign(res.anchors().begin(), res.anchors().end());
  return st;
}

grpc::Status Client::GetAnchor(const std::string& id, api::Anchor* out) {
  auto ctx = NewContext();
  api::GetAnchorRequest req;
  req.set_id(id);
  return anchors_->GetAnchor(ctx.get(), req, out);
}

grpc::Status Client::CreateAnchor(const api::Anchor& anchor, api::Anchor* out) {
  auto ctx = NewContext();
  api::CreateAnchorRequest req;
  *req.mutable_anchor() = anchor;
  api::AnchorResponse res;
  grpc::Status st = anchors_->CreateAnchor(ctx.get(), req, &res);
  if (st.ok() && out) *out = res.anchor();
  return st;
}

grpc::Status Client::UpdateAnchor(const api::UpdateAnchorRequest& patch, api::Anchor* out) {
  auto ctx = NewContext();
  api::AnchorResponse res;
  grpc::Status st = anchors_->UpdateAnchor(ctx.get(), patch, &res);
  if (st.ok() && out) *out = res.anchor();
  return st;
}

grpc::Status Client::DeleteAnchor(const std::string& id) {
  auto ctx = NewContext();
  api::DeleteAnchorRequest req;
  req.set_id(id);
  google::protobuf::Empty res;
  return anchors_->DeleteAnchor(ctx.get(), req, &res);
}

grpc::Status Client::LatestPositions(std::vector<api::PositionSample>* out) {
  auto ctx = NewContext();
  api::GetLatestPositionsResponse res;
  grpc::Status st = positions_->GetLatestPositions(ctx.get(), api::GetLatestPositionsRequest(), &res);
  if (st.ok()) out->assign(res.positions().begin(), res.positions().end());
  return st;
}

PositionWatch::PositionWatch(Client& client, WatchOptions options,
                             std::function<void(const api::PositionUpdate&)> on_update,
                             std::function<void(const grpc::Status&)> on_status)
    : client_(client),
      options_(std::move(options)),
      on_update_(std::move(on_update)),
      on_status_(std::move(on_status)),
      thread_([this] { Loop(); }) {}

PositionWatch::~PositionWatch() { Stop(); }

void PositionWatch::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    if (ctx_ != nullptr) ctx_->TryCancel();
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PositionWatch::Loop() {
  auto backoff = options_.min_backoff;
  api::WatchPositionsRequest req;
  for (uint64_t t : options_.tag_ids) req.add_tag_ids(t);
  while (!stop_.load()) {
    auto ctx = client_.NewContext(/*streaming=*/true);
    ctx->set_wait_for_ready(true);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) break;
      ctx_ = ctx.get();
    }
    auto reader = client_.positions().WatchPositions(ctx.get(), req);
    reader->WaitForInitialMetadata();
    const bool opened = ctx->GetServerInitialMetadata().count("uwb-stream") > 0;
    if (opened) {
      connects_++;
      connected_ = true;
      backoff = options_.min_backoff;
    }
    api::PositionUpdate u;
    while (reader->Read(&u)) {
      received_++;
      if (on_update_) on_update_(u);
    }
    connected_ = false;
    const grpc::Status st = reader->Finish();
    {
      std::lock_guard<std::mutex> lock(mu_);
      ctx_ = nullptr;
    }
    if (on_status_) on_status_(st);
    if (st.error_code() == grpc::StatusCode::UNAUTHENTICATED ||
        st.error_code() == grpc::StatusCode::PERMISSION_DENIED) {
      break;
    }
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, backoff, [this] { return stop_.load(); });
    backoff = std::min(backoff * 2, options_.max_backoff);
  }
  running_ = false;
}

}  // namespace uwb::client
