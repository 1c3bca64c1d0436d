// Gateway: the wiring of GatewayCore to asio sockets, timers and the store thread (see gateway.h).
#include "daemon/ingest/gateway.h"

#include <spdlog/spdlog.h>

#include <boost/asio/post.hpp>
#include <algorithm>
#include <chrono>

#include "core/protocol/protocol_init.h"
#include "daemon/core/gateway_core.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/ota/rollout_feed.h"
#include "daemon/ota/store_fleet.h"
#include "daemon/store/survey_csv.h"

namespace uwb {
namespace {

GatewayCoreOptions CoreOptionsOf(const GatewayOptions& o) {
  GatewayCoreOptions c;
  c.registry = RegistryOptions{o.enroll, o.max_pending_devices, o.auto_approve_per_minute, o.auto_approve_max_total};
  c.rate_limit = o.rate_limit;
  c.hello_rate_limit = o.hello_rate_limit;
  c.backoff = o.backoff;
  c.history = HistoryOptions{o.history_retention_days, o.history_batch_ms, o.history_downsample_ms,
                             o.history_downsample_after_hours};
  c.ota = o.ota;
  return c;
}

constexpr int64_t kMaxTickNs = 50'000'000;  // the timer fires at least this often
constexpr int64_t kRolloutTickNs = 1'000'000'000;  // RolloutEngine::Tick

}  // namespace

Gateway::Gateway(GatewayOptions options, const KeyPair& gateway_key, MetricsRegistry* metrics, PositionHub* hub)
    : options_(std::move(options)),
      metrics_(metrics),
      ota_control_([this](std::function<void(GatewayCore&)> work) {
        boost::asio::post(io_, [this, work = std::move(work)] { work(*core_); });
      }),
      tick_timer_(io_) {
  core_ = std::make_unique<GatewayCore>(CoreOptionsOf(options_), gateway_key, clock_, transport_, executor_,
                                        *metrics_, *hub);
  udp_.set_kernel_drop_counter(&metrics_->AddCounter(
      "uwbd_udp_kernel_drops_total",
      "Device-protocol datagrams the kernel dropped before uwbd read them (receive buffer full; SO_RXQ_OVFL)."));
}

Gateway::~Gateway() { Stop(); }

void Gateway::ThreadStoreExecutor::Submit(std::unique_ptr<StoreJob> job) {
  std::shared_ptr<StoreJob> shared(std::move(job));
  boost::asio::post(g_.store_io_, [this, shared] {
    shared->Run(*g_.store_);
    if (shared->has_completion()) boost::asio::post(g_.io_, [shared] { shared->Complete(); });
  });
}

void Gateway::SetEnrollMode(EnrollMode mode) {
  boost::asio::post(io_, [this, mode] { core_->SetEnrollMode(mode); });
}

void Gateway::SetHistoryOptions(uint32_t retention_days, uint32_t batch_ms, uint32_t downsample_ms,
                                uint32_t downsample_after_hours) {
  const HistoryOptions h{retention_days, batch_ms, downsample_ms, downsample_after_hours};
  boost::asio::post(io_, [this, h] { core_->SetHistoryOptions(h); });
}

uint64_t Gateway::dropped(DropReason r) const { return core_->dropped(r); }

Status Gateway::Start() {
  if (!ProtocolInit().ok()) return Status(StatusCode::kInternal, "libsodium cannot initialise");
  auto opened = Store::Open(options_.state_dir + "/uwbd.db");
  if (!opened.ok()) return Status(opened.status().code(), "store: " + opened.status().ToString());
  store_ = std::move(opened).value();

  if (!options_.survey.empty()) {
    auto rows = LoadSurveyCsvFile(options_.survey);
    if (!rows.ok()) return Status(rows.status().code(), "survey: " + rows.status().ToString());
    auto report = store_->ImportSurvey(*rows, SurveyImportMode::kAddMissingOnly, "uwbd --survey");
    if (!report.ok()) return Status(report.status().code(), "survey: " + report.status().ToString());
    spdlog::info("survey {}: {} anchors added, {} kept as edited", options_.survey, report->added.size(),
                 report->kept_existing.size());
  }
  if (Status st = core_->Load(*store_, clock_.now()); !st.ok()) {
    return Status(st.code(), "store: " + st.ToString());
  }
  if (Status st = ChunkServer::Validate(options_.ota); !st.ok()) return st;
  auto firmware = FirmwareRepository::Open(options_.state_dir, options_.firmware, *store_);
  if (!firmware.ok()) return Status(firmware.status().code(), "firmware: " + firmware.status().ToString());
  firmware_ = std::move(firmware).value();
  core_->SetFirmwareImages(*firmware_);
  if (Status st = OpenRollouts(); !st.ok()) return Status(st.code(), "rollouts: " + st.ToString());
  if (const Status st = udp_.Open(options_.bind, options_.udp_port); !st.ok()) {
    return Status(st.code(), "udp " + options_.bind + ":" + std::to_string(options_.udp_port) + ": " + st.message());
  }
  for (int fd : udp_.fds()) {
    descriptors_.push_back(std::make_unique<boost::asio::posix::stream_descriptor>(io_, fd));
  }
  spdlog::info("udp listening on {} port {} ({} socket{}), {} devices, {} anchors, config revision {}",
               options_.bind, udp_.port(), udp_.fds().size(), udp_.fds().size() == 1 ? "" : "s",
               core_->registry().devices().size(), core_->publisher().anchor_rows(), core_->revision());
  for (size_t i = 0; i < descriptors_.size(); ++i) WaitRead(i);
  ArmTick(core_->OnTick(clock_.now()));
  // From here on the store belongs to the store thread, the core to the gateway thread.
  store_work_ = std::make_unique<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>>(
      store_io_.get_executor());
  store_thread_ = std::thread([this] { store_io_.run(); });
  work_ = std::make_unique<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>>(
      io_.get_executor());
  started_ = true;
  thread_ = std::thread([this] { io_.run(); });
  return Status::Ok();
}

void Gateway::Stop() {
  if (started_) {
    started_ = false;
    boost::asio::post(io_, [this] {
      boost::system::error_code ignored;
      tick_timer_.cancel();
      for (auto& d : descriptors_) {
        d->cancel(ignored);
        d->release();  // UdpEndpoints owns and closes the fds
      }
      work_.reset();
      io_.stop();  // a handler that was already due may have re-armed a wait: do not wait for it
    });
    if (thread_.joinable()) thread_.join();
    descriptors_.clear();
    udp_.Close();
    // The gateway thread is gone: hand the core's last state to the store thread, let that drain
    // its queue (everything posted so far runs) and end.
    core_->Flush(clock_.now());
    store_work_.reset();
    if (store_thread_.joinable()) store_thread_.join();
  }
  // Nothing posts to the store thread any more: the engine can go (before the store it uses).
  if (firmware_) firmware_->set_in_use(nullptr);
  rollouts_.reset();
  if (store_) {
    if (auto st = store_->FlushPositions(); !st.ok()) spdlog::warn("store flush: {}", st.ToString());
    store_.reset();
  }
}

Status Gateway::OpenRollouts() {
  RolloutEngineDeps deps;
  Store* store = store_.get();
  FirmwareRepository* repo = firmware_.get();
  deps.store = store;
  deps.control = &ota_control_;
  deps.clock = &clock_;
  deps.fleet = [store] { return FleetFromStore(*store); };
  deps.image = [store, repo](uint32_t image_id) -> std::optional<ImageInfo> {
    Result<FirmwareImageRecord> r = repo->Get(*store, image_id);
    if (!r.ok()) return std::nullopt;
    return ImageInfo{image_id, r->version, std::to_string(r->hardware_revision)};
  };
  deps.on_event = rollout_events_;
  // Start() runs before the store thread: the store is used directly here, as by core_->Load.
  auto engine = RolloutEngine::Open(std::move(deps));
  if (!engine.ok()) return engine.status();
  rollouts_ = std::move(engine).value();
  // Delete runs on the store thread, where the engine lives.
  firmware_->set_in_use([engine = rollouts_.get()](uint32_t image_id) { return engine->ImageInUse(image_id); });
  // Every OtaStatus and every new session of an approved board goes to the engine, on the store
  // thread; every OtaStatus also to the device OTA table, with its image's size (FindImage is
  // thread-safe and in memory).
  core_->SetOtaStatusHandler([this, repo](uint64_t device_id, const v1::OtaStatus& status, const Now& now) {
    auto msg = std::make_shared<v1::UplinkMessage>();
    *msg->mutable_ota_status() = status;
    uint32_t size = 0;
    if (status.image_id() != 0) {
      if (const std::optional<StoredImage> image = repo->FindImage(status.image_id())) size = image->size_bytes;
    }
    const int64_t wall_ms = now.wall_ms();
    boost::asio::post(store_io_, [this, device_id, msg, size, wall_ms] {
      device_ota_.Apply(device_id, msg->ota_status(), size, wall_ms);
      FeedRolloutEngine(*rollouts_, device_id, *msg);
    });
  });
  core_->SetBoardOnlineHandler([this](uint64_t device_id, const std::string& firmware_version) {
    auto msg = std::make_shared<v1::UplinkMessage>();
    msg->mutable_hello()->set_device_id(device_id);
    msg->mutable_hello()->set_firmware_version(firmware_version);
    boost::asio::post(store_io_, [this, device_id, msg] { FeedRolloutEngine(*rollouts_, device_id, *msg); });
  });
  return Status::Ok();
}

// ---- events ----

void Gateway::WaitRead(size_t index) {
  descriptors_[index]->async_wait(boost::asio::posix::stream_descriptor::wait_read,
                                  [this, index](const boost::system::error_code& ec) {
                                    if (ec) return;
                                    Drain(index);
                                    WaitRead(index);
                                  });
}

void Gateway::Drain(size_t index) {
  // Bounded work per wake-up (16 batches) so the other socket and the timers get their turn.
  for (int round = 0; round < 16; ++round) {
    const size_t n = udp_.Receive(index, batch_);
    if (n == 0) return;
    const Now now = clock_.now();
    for (size_t i = 0; i < n; ++i) core_->OnDatagram(batch_[i], now);
    if (n < UdpEndpoints::kBatch) return;
  }
}

void Gateway::ArmTick(int64_t due_mono_ns) {
  const int64_t now = clock_.now().mono_ns;
  const int64_t wait = std::clamp<int64_t>(due_mono_ns - now, 1'000'000, kMaxTickNs);
  tick_timer_.expires_after(std::chrono::nanoseconds(wait));
  tick_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec) return;
    const Now now = clock_.now();
    if (rollouts_ && now.mono_ns - last_rollout_tick_ns_ >= kRolloutTickNs) {
      last_rollout_tick_ns_ = now.mono_ns;  // the engine's timeouts and wave advances
      boost::asio::post(store_io_, [this] { rollouts_->Tick(); });
    }
    ArmTick(core_->OnTick(now));
  });
}

// ---- GatewayControl ----

std::future<Result<ControlReply>> Gateway::Post(std::function<void(GatewayCore&, std::function<void(Result<ControlReply>)>)> op) {
  auto promise = std::make_shared<std::promise<Result<ControlReply>>>();
  std::future<Result<ControlReply>> future = promise->get_future();
  boost::asio::post(io_, [this, promise, op = std::move(op)] {
    op(*core_, [promise](Result<ControlReply> r) { promise->set_value(std::move(r)); });
  });
  return future;
}

std::future<Result<ControlReply>> Gateway::ApproveDevice(uint64_t device_id, std::optional<DeviceRole> role) {
  return Post([device_id, role](GatewayCore& c, auto done) { c.ApproveDevice(device_id, role, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::RejectDevice(uint64_t device_id) {
  return Post([device_id](GatewayCore& c, auto done) { c.RejectDevice(device_id, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::ChangeSurvey(std::function<Status(Store&)> change) {
  return Post([change = std::move(change)](GatewayCore& c, auto done) { c.ChangeSurvey(change, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::UpsertAnchor(const AnchorEdit& edit) {
  return Post([edit](GatewayCore& c, auto done) { c.UpsertAnchor(edit, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::DeleteAnchor(const std::string& anchor_id) {
  return Post([anchor_id](GatewayCore& c, auto done) { c.DeleteAnchor(anchor_id, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::SetSiteSettings(const std::string& json) {
  return Post([json](GatewayCore& c, auto done) { c.SetSiteSettings(json, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::SendCommand(uint64_t device_id, BoardCommand command, uint32_t duration_ms) {
  return Post([device_id, command, duration_ms](GatewayCore& c, auto done) {
    c.SendCommand(device_id, command, duration_ms, std::move(done));
  });
}

std::future<Result<ControlReply>> Gateway::StartCalibration(const CalibrationOptions& options) {
  return Post([options](GatewayCore& c, auto done) { c.StartCalibration(options, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::AcceptCalibration(uint32_t run_id, std::vector<std::string> anchor_ids,
                                                             std::string who) {
  return Post([run_id, anchor_ids = std::move(anchor_ids), who = std::move(who)](GatewayCore& c, auto done) {
    c.AcceptCalibration(run_id, anchor_ids, who, std::move(done));
  });
}
std::future<Result<ControlReply>> Gateway::ReadCalibration(std::function<void(const CalibrationRun*, int64_t)> read) {
  return Post([this, read = std::move(read)](GatewayCore& c, auto done) {
    read(c.calibration(), clock_.now().mono_ns);
    done(ControlReply{});
  });
}

std::future<Result<ControlReply>> Gateway::StartTagCalibration(const TagCalibrationRequest& request) {
  return Post([request](GatewayCore& c, auto done) { c.StartTagCalibration(request, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::AcceptTagCalibration(uint32_t id, bool force, std::string who) {
  return Post([id, force, who = std::move(who)](GatewayCore& c, auto done) {
    c.AcceptTagCalibration(id, force, who, std::move(done));
  });
}
std::future<Result<ControlReply>> Gateway::ReadTagCalibration(
    std::function<void(const TagCalibration*, const DeviceRecord*, int64_t)> read) {
  return Post([this, read = std::move(read)](GatewayCore& c, auto done) {
    const TagCalibration* t = c.tag_calibration();
    const GatewayDevice* dev = t != nullptr ? c.registry().Find(t->request().tag) : nullptr;
    read(t, dev != nullptr ? &dev->record : nullptr, clock_.now().mono_ns);
    done(ControlReply{});
  });
}

void Gateway::RunOnStore(std::function<void(Store&)> work) {
  boost::asio::post(store_io_, [this, work = std::move(work)] { work(*store_); });
}

}  // namespace uwb
