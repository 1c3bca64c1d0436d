// GatewayCore: the gateway's logic as one single-threaded object driven by events, each with an
// explicit Now — a datagram, a tick, an operator change, a store completion — over an injected
// Clock, DatagramTransport and StoreExecutor. It owns the parts and routes between them:
//
//   datagram -> FrameIntake -> DeviceRegistry (Hello, handshake proof, session, approval)
//                           -> TagTracking (RangeReport, PositionReport) -> PositionHub, HistoryBatcher
//                           -> ConfigPublisher (ConfigAck, Heartbeat) -> DeviceRegistry::SendDownlink
//                           -> TagScheduler (answers, server estimates, still flags, TagScheduleAck)
//                              -> DeviceRegistry::SendDownlink (TagSchedule)
//   operator change -> ControlQueue -> DeviceRegistry / ConfigPublisher -> StoreExecutor -> completion
//   OtaChunkRequest -> ChunkServer (paced) -> DeviceRegistry::SendDownlink (OtaChunk, one per datagram)
//   OtaStatus -> the OTA status handler (the rollout engine's); TRIAL also re-pushes the config (the
//                board's health check needs a ConfigPush acked since its boot)
//   new session of an approved board, approval of a board in session -> the board-online handler
//                (the rollout engine's)
//   tick -> ChunkServer (paced chunks), HistoryBatcher (store batches), ConfigPublisher (retransmissions), TagTracking
//           (cross-check ageing), DeviceRegistry (handshake expiry), metrics
//
// The same object runs in uwbd (daemon/ingest/gateway.h wires it to asio sockets, timers and the
// store thread) and in the deterministic tests (tests/gateway/gateway_harness.h: fake clock,
// in-memory transport, a store executor that stalls or fails on purpose).
// Thread-safety: none. Every call, and every StoreJob completion, on one thread.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>
#include <optional>
#include <string>

#include "core/protocol/session_keys.h"
#include "daemon/configpush/retry_backoff.h"
#include "daemon/core/calibration_events.h"
#include "daemon/core/board_settings_push.h"
#include "daemon/core/calibration_run.h"
#include "daemon/core/clock.h"
#include "daemon/core/config_publisher.h"
#include "daemon/core/control_queue.h"
#include "daemon/core/datagram_transport.h"
#include "daemon/core/device_registry.h"
#include "daemon/core/drop_counters.h"
#include "daemon/core/frame_intake.h"
#include "daemon/core/history_batcher.h"
#include "daemon/core/store_executor.h"
#include "daemon/core/tag_calibration.h"
#include "daemon/core/tag_scheduler.h"
#include "daemon/core/tag_tracking.h"
#include "daemon/firmware/chunk_server.h"
#include "daemon/ingest/rate_limiter.h"

namespace uwb {

class Counter;
class Gauge;
class MetricsRegistry;
class PositionHub;

struct GatewayCoreOptions {
  RegistryOptions registry;                        // enroll mode, pending limit, auto-approve caps
  RateLimitOptions rate_limit;                     // all datagrams, per source address
  RateLimitOptions hello_rate_limit{5, 20, 4096};  // Hellos and answers to unauthenticated frames, per source
  BackoffOptions backoff;                          // ConfigPush retransmission
  HistoryOptions history;
  TagSchedulerOptions scheduler;                   // per-tag scheduling, when the site settings turn it on
  ChunkServerOptions ota;                          // firmware chunk serving: rates, chunk size, window
};

// The image source before SetFirmwareImages: serves nothing.
class NoFirmwareImages final : public FirmwareImageSource {
 public:
  std::optional<StoredImage> FindImage(uint32_t) const override { return std::nullopt; }
  Result<size_t> ReadImage(uint32_t, uint32_t, std::span<uint8_t>) const override {
    return Status(StatusCode::kNotFound, "no firmware repository");
  }
};

class GatewayCore final : private RegistryListener {
 public:
  using Done = std::function<void(Result<ControlReply>)>;
  static constexpr int64_t kSlowTickNs = 200'000'000;  // cross-check ageing, handshake expiry, metrics

  GatewayCore(GatewayCoreOptions options, const KeyPair& gateway_key, const Clock& clock,
              DatagramTransport& transport, StoreExecutor& store, MetricsRegistry& metrics, PositionHub& hub);
  ~GatewayCore() override;
  GatewayCore(const GatewayCore&) = delete;
  GatewayCore& operator=(const GatewayCore&) = delete;

  // Start-up, before any event: devices, site settings, survey and the latest revision from
  // `store` (used directly: nothing else runs yet); a new revision if the site config changed.
  Status Load(Store& store, const Now& now);

  void OnDatagram(const ReceivedDatagram& d, const Now& now);
  // Housekeeping due at `now`. Returns the monotonic time of the next thing due (call again by then).
  int64_t OnTick(const Now& now);
  // Hands the pending position history and last-seen times to the store now (shutdown).
  void Flush(const Now& now);

  // Operator changes, run one at a time in order; `done` on this thread once durable, with the
  // latest revision. (GatewayControl's contract, daemon/devices/gateway_control.h.)
  void ApproveDevice(uint64_t id, std::optional<DeviceRole> role, Done done);
  void RejectDevice(uint64_t id, Done done);
  void ChangeSurvey(ConfigPublisher::SurveyChange change, Done done);
  void UpsertAnchor(const AnchorEdit& edit, Done done);
  void DeleteAnchor(const std::string& anchor_id, Done done);
  void SetSiteSettings(const std::string& json, Done done);
  void SendCommand(uint64_t id, BoardCommand command, uint32_t duration_ms, Done done);
  // Calibration run (issue 13; calibration_run.h, docs/calibration.md "Calibration run"): one at a
  // time. Start plans it from the survey and the config (kInvalidArgument naming an unknown or
  // unboarded anchor, fewer than 3 anchors, a plan that does not fit; kFailedPrecondition while
  // another runs) and makes the calibration revision; `done` has its id in calibration_run. The
  // core then collects, restores the normal schedule (a revision without the plan) and solves.
  // Accept (run finished kDone) writes the proposed delays (and positions, self-survey) of
  // `anchor_ids` (empty: every acceptable anchor) as one survey change by `who` (the store's anchor
  // history keeps before/after), which becomes a revision the boards ack as usual; an anchor not
  // acceptable is refused by name and nothing is written.
  void StartCalibration(CalibrationOptions options, Done done);
  void AcceptCalibration(uint32_t run_id, std::vector<std::string> anchor_ids, std::string who, Done done);
  // Every run is stored (Store::SaveCalibrationRun) when it starts, when it finishes and on every
  // accept; Load serves the latest one again, and an accept of a kDone run works after a restart
  // (refused, naming the anchor, when the survey changed since the run: CheckSurveyUnchanged). A
  // run that was going when uwbd stopped is loaded kFailed, kRestartedDuringRunMessage (the
  // first revision after the restart is built without the plan: ConfigPublisher::Load).
  const CalibrationRun* calibration() const { return calibration_.get(); }
  // Tag calibration at a surveyed point (issue 13; tag_calibration.h, docs/calibration.md "Tag
  // calibration"): one at a time. Start checks the tag (known, approved, a tag), the point (finite,
  // within 10 km) and the duration ((0, 300] s), snapshots the survey's anchors with approved boards
  // of the config (at least 3, else kFailedPrecondition) and collects the tag's RangeReports for the
  // duration, then solves (kDone or kFailed). Accept (kDone; a result flagged inconsistent only with
  // `force`, else kFailedPrecondition quoting the flag) stores the proposed delay as the tag's own
  // (Store::SetDeviceAntennaDelay: history by `who`) and sends the tag its BoardSettings
  // (BoardSettingsPush: retransmitted until acked; sent again when its session starts unacked).
  // Every calibration is kept in the store (table tag_calibrations: written when it starts, when it
  // finishes and on accept); Load serves the latest again, so a kDone one can be accepted after a
  // restart; one collecting when uwbd stopped is loaded kFailed, kRestartedDuringTagCalibration.
  // An accept is refused (kFailedPrecondition, nothing written) when the tag's stored delay is no
  // longer the one the calibration started from (another accept or an edit since).
  void StartTagCalibration(TagCalibrationRequest request, Done done);
  void AcceptTagCalibration(uint32_t id, bool force, std::string who, Done done);
  const TagCalibration* tag_calibration() const { return tag_calibration_.get(); }
  const BoardSettingsPush& board_settings() const { return settings_push_; }

  // ---- firmware updates (issue 14; daemon/firmware/chunk_server.h) ----
  // The images served to boards (uwbd: the FirmwareRepository). Until set, none: every
  // OtaChunkRequest is dropped as unknown_image. `images` must outlive the core.
  void SetFirmwareImages(const FirmwareImageSource& images) { chunks_.set_images(images); }
  void ClearFirmwareImages() { chunks_.set_images(no_images_); }
  // Sends the board the OtaOffer of `image_id` (ChunkServer::MakeOffer), alone in a Downlink; the
  // board then asks for chunks, which the core serves. Offering the same image again makes the board
  // resume. kNotFound (unknown image or device), kFailedPrecondition (the device is not approved or
  // has no session now: offer again when it has, e.g. from the OTA status handler or a tick).
  // The rollout engine calls it on the core thread.
  Status OfferImage(uint64_t device_id, uint32_t image_id);
  // Called with every OtaStatus an approved board sends (its device id, the status, the time). One
  // handler; an empty function removes it. The rollout engine sets it.
  using OtaStatusHandler = std::function<void(uint64_t device_id, const v1::OtaStatus& status, const Now& now)>;
  void SetOtaStatusHandler(OtaStatusHandler handler) { ota_status_ = std::move(handler); }
  // Called when an approved board proves a new session (its Hello), or a pending board with a
  // session is approved, with the firmware version its Hello named. One handler; empty removes it. The rollout engine's OnBoardOnline.
  using BoardOnlineHandler = std::function<void(uint64_t device_id, const std::string& firmware_version)>;
  void SetBoardOnlineHandler(BoardOnlineHandler handler) { board_online_ = std::move(handler); }
  const ChunkServer& chunks() const { return chunks_; }

  void SetEnrollMode(EnrollMode mode) { registry_.set_enroll_mode(mode); }
  void SetHistoryOptions(const HistoryOptions& options) { history_.set_options(options); }

  int64_t revision() const { return publisher_.revision(); }
  uint64_t dropped(DropReason r) const { return drops_.value(r); }
  const DeviceRegistry& registry() const { return registry_; }
  const ConfigPublisher& publisher() const { return publisher_; }
  const TagTracking& tracking() const { return tracking_; }
  const TagScheduler& scheduler() const { return scheduler_; }
  const HistoryBatcher& history() const { return history_; }
  void RefreshMetrics();

 private:
  // RegistryListener
  void OnApprovedSession(GatewayDevice& dev, const Now& now) override;
  void AutoApprove(uint64_t device_id) override;

  void Control(std::function<void(Done)> op, Done done);
  void Approve(uint64_t id, std::optional<DeviceRole> role, Done done);
  void Reject(uint64_t id, Done done);
  void HandleUplink(GatewayDevice& dev, const v1::Uplink& up, int64_t rx_ns, const Now& now);
  void DriveCalibration(const Now& now);
  // The latest stored run back as calibration_ (an unfinished one marked failed and stored again).
  void LoadCalibration(Store& store, const Now& now);
  // Writes the run's record (store table calibration_runs), fire and forget, in submission order.
  void PersistCalibration(CalibrationRun& run);
  // kFailedPrecondition naming the anchor when the survey changed since the run in a way that makes
  // accepting it unsafe: removed, another board, another delay or position than the run started from.
  Status CheckSurveyUnchanged(const CalibrationRun& run, const std::vector<const CalibrationAnchorResult*>& chosen) const;
  void EndCalibration();
  void DriveTagCalibration(const Now& now);
  // The latest stored tag calibration back as tag_calibration_ (a collecting one failed, stored again).
  void LoadTagCalibration(Store& store, const Now& now);
  // Writes the calibration's record (store table tag_calibrations), fire and forget, in order.
  void PersistTagCalibration(const TagCalibration& t);

  const Clock& clock_;
  StoreExecutor& store_;
  DropCounters drops_;
  SourceRateLimiter hello_limiter_;
  HistoryBatcher history_;
  TagTracking tracking_;
  DeviceRegistry registry_;
  TagScheduler scheduler_;
  v1::Downlink schedule_downlink_;
  ConfigPublisher publisher_;
  FrameIntake intake_;
  ControlQueue control_;
  NoFirmwareImages no_images_;
  ChunkServer chunks_;
  v1::Downlink ota_downlink_;
  OtaStatusHandler ota_status_;
  BoardOnlineHandler board_online_;
  int64_t ota_due_ns_ = INT64_MAX;
  int64_t last_slow_tick_ns_ = INT64_MIN / 2;
  Counter* schedules_sent_ = nullptr;
  Counter* schedule_acks_ = nullptr;
  Counter* schedules_refused_ = nullptr;
  Gauge* starved_tags_ = nullptr;
  TagScheduler::Counters reported_;
  std::unique_ptr<CalibrationRun> calibration_;
  BoardSettingsPush settings_push_;
  v1::Downlink settings_downlink_;
  std::unique_ptr<TagCalibration> tag_calibration_;
  uint32_t next_tag_calibration_id_ = 0;
  CalibrationEvents calibration_events_;  // publishes the run's changes on the hub
  uint32_t next_run_id_ = 0;  // from the wall clock at the first run: ids differ across restarts  // the scheduler's counters at the last RefreshMetrics
};

}  // namespace uwb
