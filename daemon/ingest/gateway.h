// Gateway: uwbd's gateway as a running service — the wiring around GatewayCore
// (daemon/core/gateway_core.h, where all the logic is): the UDP sockets (udp_socket.h, drained with
// recvmmsg in batches of 64 into preallocated buffers), the asio timer that drives the core's
// housekeeping, the gateway thread that runs both, the store thread that owns the Store, and the
// GatewayControl futures of the public API. See docs/architecture.md, "Gateway core".
//
// Threads: the gateway thread runs every GatewayCore call (datagrams, ticks, operator changes and
// store completions). The store thread runs every Store call after Start; the gateway thread never
// waits for it: work is posted there (ThreadStoreExecutor) and its outcome posted back. Start() uses
// the Store directly before either thread runs.
// Thread-safety: Start/Stop from one thread; GatewayControl, RunOnStore, SetEnrollMode and
// SetHistoryOptions from any (they post to the gateway or store thread).
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <array>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/protocol/session_keys.h"
#include "daemon/app/settings.h"
#include "daemon/configpush/retry_backoff.h"
#include "daemon/core/clock.h"
#include "daemon/core/datagram_transport.h"
#include "daemon/core/drop_counters.h"
#include "daemon/core/store_executor.h"
#include "daemon/devices/gateway_control.h"
#include "daemon/firmware/chunk_server.h"
#include "daemon/firmware/firmware_repository.h"
#include "daemon/ingest/gateway_ota_control.h"
#include "daemon/ingest/rate_limiter.h"
#include "daemon/ingest/udp_socket.h"
#include "daemon/ota/device_ota_table.h"
#include "daemon/ota/rollout_engine.h"
#include "daemon/store/store.h"

namespace uwb {

class GatewayCore;
class MetricsRegistry;
class PositionHub;

struct GatewayOptions {
  std::string state_dir = "./uwbd-state";  // database: <state_dir>/uwbd.db
  std::string bind = "127.0.0.1";
  uint16_t udp_port = 7710;
  EnrollMode enroll = EnrollMode::kManual;
  std::string survey;                       // CSV merged at start (add missing anchors only)
  RateLimitOptions rate_limit;              // all datagrams, per source address
  RateLimitOptions hello_rate_limit{5, 20, 4096};  // Hellos, per source address
  size_t max_pending_devices = 1024;        // more unknown boards are dropped (pending_limit)
  uint32_t auto_approve_per_minute = 10;    // enroll=auto: approvals per minute at most
  uint32_t auto_approve_max_total = 100;    // enroll=auto: approvals per uwbd run at most
  BackoffOptions backoff;                   // ConfigPush retransmission
  uint32_t history_retention_days = 30;     // position history kept (days); 0 = forever
  uint32_t history_batch_ms = 250;          // position history batch period (a crash loses at most one)
  uint32_t history_downsample_ms = 1000;    // older history: one sample per tag, source and interval; 0 = off
  uint32_t history_downsample_after_hours = 24;  // age from which history is downsampled
  FirmwareRepositoryOptions firmware;       // trusted release keys, hardware revisions (issue 14)
  ChunkServerOptions ota;                   // chunk serving rates
};

class Gateway final : public GatewayControl {
 public:
  Gateway(GatewayOptions options, const KeyPair& gateway_key, MetricsRegistry* metrics, PositionHub* hub);
  ~Gateway() override;
  Gateway(const Gateway&) = delete;
  Gateway& operator=(const Gateway&) = delete;

  // Opens the store, merges the survey, loads devices/anchors/settings, makes a config revision if
  // the site config changed, binds the sockets and starts the threads. The error names the step
  // ("store: ...", "survey: ...", "udp 127.0.0.1:7710: ...").
  Status Start();
  // Stops the threads, flushes and closes the store. Idempotent.
  void Stop();
  uint16_t udp_port() const { return udp_.port(); }
  void SetEnrollMode(EnrollMode mode);
  void SetHistoryOptions(uint32_t retention_days, uint32_t batch_ms, uint32_t downsample_ms,
                         uint32_t downsample_after_hours);

  // GatewayControl
  std::future<Result<ControlReply>> ApproveDevice(uint64_t device_id, std::optional<DeviceRole> role) override;
  std::future<Result<ControlReply>> RejectDevice(uint64_t device_id) override;
  std::future<Result<ControlReply>> ChangeSurvey(std::function<Status(Store&)> change) override;
  std::future<Result<ControlReply>> UpsertAnchor(const AnchorEdit& edit) override;
  std::future<Result<ControlReply>> DeleteAnchor(const std::string& anchor_id) override;
  std::future<Result<ControlReply>> SetSiteSettings(const std::string& json) override;
  std::future<Result<ControlReply>> SendCommand(uint64_t device_id, BoardCommand command, uint32_t duration_ms) override;
  std::future<Result<ControlReply>> StartCalibration(const CalibrationOptions& options) override;
  std::future<Result<ControlReply>> AcceptCalibration(uint32_t run_id, std::vector<std::string> anchor_ids,
                                                      std::string who) override;
  std::future<Result<ControlReply>> ReadCalibration(std::function<void(const CalibrationRun*, int64_t)> read) override;
  std::future<Result<ControlReply>> StartTagCalibration(const TagCalibrationRequest& request) override;
  std::future<Result<ControlReply>> AcceptTagCalibration(uint32_t id, bool force, std::string who) override;
  std::future<Result<ControlReply>> ReadTagCalibration(
      std::function<void(const TagCalibration*, const DeviceRecord*, int64_t)> read) override;

  // Runs `work` on the store thread with the store (the API's reads and bookkeeping writes that
  // do not affect boards: sites, notes, tokens), after the writes queued before it. Thread-safe;
  // `work` must own what it captures. Never runs on the gateway thread.
  void RunOnStore(std::function<void(Store&)> work);

  // The firmware repository (after Start; null before). Its Add/List/Get/Delete need the store:
  // call them inside RunOnStore. The core serves its images to boards.
  FirmwareRepository* firmware() { return firmware_.get(); }

  // The rollout engine (issue 14; after Start, null before). It lives on the store thread: call it
  // inside RunOnStore only. Start opens it from the store (continuing unfinished rollouts), feeds it
  // every approved board's new session (Hello) and OtaStatus, ticks it once a second, commands the
  // boards through GatewayOtaControl and makes it the repository's in-use check.
  RolloutEngine* rollouts() { return rollouts_.get(); }
  // Each board's latest OtaStatus since start (issues 14, 16; device_ota_table.h), with the size of
  // its image from the repository. Lives on the store thread like the engine: call it inside
  // RunOnStore only. Fed with every OtaStatus of an approved board, before the rollout engine.
  DeviceOtaTable* device_ota() { return &device_ota_; }
  // Before Start: every rollout event, on the store thread after it is stored (uwbd: the hub).
  void SetRolloutEventSink(std::function<void(const RolloutEventRecord&)> sink) { rollout_events_ = std::move(sink); }

  // Datagrams dropped for `r` so far. Thread-safe.
  uint64_t dropped(DropReason r) const;

 private:
  class UdpTransport final : public DatagramTransport {
   public:
    explicit UdpTransport(UdpEndpoints& udp) : udp_(udp) {}
    bool Send(std::span<const uint8_t> bytes, const PeerAddress& to) override { return udp_.Send(bytes, to); }

   private:
    UdpEndpoints& udp_;
  };
  // Jobs run on the store thread, in order; completions are posted to the gateway thread.
  class ThreadStoreExecutor final : public StoreExecutor {
   public:
    explicit ThreadStoreExecutor(Gateway& g) : g_(g) {}
    void Submit(std::unique_ptr<StoreJob> job) override;

   private:
    Gateway& g_;
  };
  // `op(core, done)` on the gateway thread, in the core's control order; the future gets the result.
  std::future<Result<ControlReply>> Post(std::function<void(GatewayCore&, std::function<void(Result<ControlReply>)>)> op);
  void WaitRead(size_t index);
  void Drain(size_t index);
  void ArmTick(int64_t due_mono_ns);
  Status OpenRollouts();  // in Start, before the threads run

  GatewayOptions options_;
  MetricsRegistry* metrics_;
  SystemClock clock_;
  UdpEndpoints udp_;
  UdpTransport transport_{udp_};
  ThreadStoreExecutor executor_{*this};
  std::unique_ptr<FirmwareRepository> firmware_;  // declared before core_: outlives it
  std::unique_ptr<GatewayCore> core_;  // gateway thread only (after Start)
  GatewayOtaControl ota_control_;      // posts to the gateway thread
  std::function<void(const RolloutEventRecord&)> rollout_events_;
  std::unique_ptr<RolloutEngine> rollouts_;  // store thread only (after Start)
  DeviceOtaTable device_ota_;                // store thread only (after Start)
  int64_t last_rollout_tick_ns_ = INT64_MIN / 2;  // gateway thread

  boost::asio::io_context io_;
  std::unique_ptr<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> work_;
  std::vector<std::unique_ptr<boost::asio::posix::stream_descriptor>> descriptors_;
  boost::asio::steady_timer tick_timer_;
  std::thread thread_;
  bool started_ = false;

  std::unique_ptr<Store> store_;  // store thread only (after Start)
  boost::asio::io_context store_io_;
  std::unique_ptr<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> store_work_;
  std::thread store_thread_;

  std::array<ReceivedDatagram, UdpEndpoints::kBatch> batch_{};
};

}  // namespace uwb
