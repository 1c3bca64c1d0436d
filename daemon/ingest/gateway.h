// Gateway: the working core of uwbd — device-protocol ingest, per-device sessions, enrollment,
// server-side estimation with cross-check, config push — on one gateway thread with its own
// io_context, and the Store on a store thread of its own (docs/architecture.md, "Gateway core").
//
// Ingest: the UDP sockets (udp_socket.h) are waited on with asio and drained with recvmmsg in
// batches of 64 into preallocated buffers; each datagram passes the per-source token bucket
// (rate_limiter.h), the FrameOpener of its device (replay window, AEAD), and is decoded into one
// reused protobuf Uplink (no per-packet heap once warm). Every drop is counted by reason in
// uwbd_datagrams_dropped_total{reason}; nothing a peer sends can stop the loop.
// Sessions: every session has fresh keys from a handshake (core/protocol/handshake.h,
// docs/protocol.md): an unsealed Hello gets a Challenge (never larger than the Hello, sent to the
// Hello's source) and nothing else; only a sealed proof that opens under the handshake's keys
// creates or replaces a device's session, and only an authenticated frame ever sets the address
// downlink goes to. Counters restart at 1 in every session; a (key, nonce) pair cannot repeat
// because the keys are new, whatever the database holds. After a restart no device has a session:
// a sealed frame that no session opens gets an empty Challenge ("say Hello"), rate-limited per
// source and never larger than that frame.
// Auto enrollment approves at most auto_approve_per_minute boards a minute and
// auto_approve_max_total per run; the rest stay pending (logged, counted).
// Store: owned by this class. Start() uses it before the threads run; afterwards only the store
// thread touches it. The gateway thread never waits for it: durable writes (a newly proven board,
// approvals, ConfigAcks, survey, config revisions) are posted to the store thread
// and their outcome is posted back to the gateway thread, which applies it to its state. Operator
// changes (GatewayControl) run one at a time, in order; each future is ready once its writes are
// committed. Position history: server estimates and tag-reported positions are collected on the
// gateway thread and handed to the store thread every history_batch_ms as one batch (one
// synchronous=NORMAL transaction, with the devices' last-seen times); history older than
// history_retention_days is pruned, and history older than history_downsample_after_hours thinned to
// one sample per tag, source and history_downsample_ms, every 10 minutes (and at the first batch).
// Thread-safety: Start/Stop from one thread; GatewayControl, RunOnStore, SetEnrollMode and
// SetHistoryOptions from any.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <atomic>
#include <cstdint>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "core/protocol/frame_codec.h"
#include "core/protocol/handshake.h"
#include "core/protocol/session_keys.h"
#include "daemon/app/settings.h"
#include "daemon/configpush/retry_backoff.h"
#include "daemon/configpush/site_config.h"
#include "daemon/devices/gateway_control.h"
#include "daemon/devices/handshake_table.h"
#include "daemon/estimation/server_estimator.h"
#include "daemon/ingest/rate_limiter.h"
#include "daemon/ingest/udp_socket.h"
#include "daemon/store/store.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

class Counter;
class Gauge;
class Histogram;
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
};

// Drop reasons (label values of uwbd_datagrams_dropped_total).
enum class DropReason : uint8_t {
  kTooLarge, kTruncated, kBadMagic, kBadVersion, kBadFlags, kWrongDirection, kWrongDevice,
  kUnsealedNotHello, kNoSession, kReplayed, kAuthFailed,  // the FrameOpener's, same order
  kUnknownDevice,     // sealed frame of a device the gateway does not know
  kRejectedDevice,    // anything from a rejected device (Hello included)
  kDecodeError,       // payload is not an Uplink
  kBadHello,          // Hello whose device id or key is malformed
  kKeyMismatch,       // Hello of a known approved/rejected device with a different key
  kRateLimited,
  kHelloRateLimited,
  kPendingLimit,
  kStoreError,
  kBadProof,          // a sealed proof that opened but carries no matching Hello
  kNotApproved,       // data (not Hello) in the session of a pending device
  kCount,
};
const char* DropReasonName(DropReason r);

class Gateway final : public GatewayControl {
 public:
  Gateway(GatewayOptions options, const KeyPair& gateway_key, MetricsRegistry* metrics, PositionHub* hub);
  ~Gateway() override;
  Gateway(const Gateway&) = delete;
  Gateway& operator=(const Gateway&) = delete;

  // Opens the store, merges the survey, loads devices/anchors/settings, makes a config revision if
  // the site config changed, binds the sockets and starts the gateway thread.
  bool Start(std::string* error);
  // Stops the thread, flushes and closes the store. Idempotent.
  void Stop();
  uint16_t udp_port() const { return udp_.port(); }
  void SetEnrollMode(EnrollMode mode);
  void SetHistoryOptions(uint32_t retention_days, uint32_t batch_ms, uint32_t downsample_ms,
                         uint32_t downsample_after_hours);

  // GatewayControl
  std::future<Result<ControlReply>> ApproveDevice(uint64_t device_id, std::optional<DeviceRole> role) override;
  std::future<Result<ControlReply>> RejectDevice(uint64_t device_id) override;
  std::future<Result<ControlReply>> UpsertAnchor(const AnchorEdit& edit) override;
  std::future<Result<ControlReply>> DeleteAnchor(const std::string& anchor_id) override;
  std::future<Result<ControlReply>> SetSiteSettings(const std::string& json) override;
  std::future<Result<ControlReply>> SendCommand(uint64_t device_id, BoardCommand command, uint32_t duration_ms) override;

  // Runs `work` on the store thread with the store (the API's reads and bookkeeping writes that
  // do not affect boards: sites, notes, tokens), after the writes queued before it. Thread-safe;
  // `work` must own what it captures. Never runs on the gateway thread.
  void RunOnStore(std::function<void(Store&)> work);

  uint64_t dropped(DropReason r) const;

 private:
  struct Device {
    DeviceRecord record;
    std::optional<DeviceRole> hello_role;
    bool session = false;         // a handshake established opener and sealer
    FrameOpener opener{Direction::kUplink};
    std::optional<FrameSealer> sealer;
    PeerAddress endpoint;         // source of the last authenticated frame
    int64_t last_touch_ns = 0;
    // config push
    int64_t pushing_revision = 0;
    RetryBackoff backoff;
    int64_t refused_revision = 0;
    int64_t reported_revision = 0;  // Heartbeat.config_revision
  };
  using Done = std::function<void(Result<ControlReply>)>;
  // A site config that differs from the current revision's (BuildConfig).
  struct ConfigCandidate {
    v1::ConfigPush config;
    std::string bytes;
    std::string summary;
    TdmaPlan plan;
    size_t anchors = 0;
    uint32_t tags = 0;
  };
  // One batch for the store thread: position samples and last-seen times.
  struct Touch {
    uint64_t device_id = 0;
    int64_t seen_at_ms = 0;
    std::optional<std::string> firmware_version;
  };

  // Operator changes: `op(done)` runs on the gateway thread after the previous one called its done.
  template <typename F>
  std::future<Result<ControlReply>> Post(F&& op);
  void EnqueueControl(std::function<void(Done)> op);
  void RunNextControl();
  // `work(Store&)` on the store thread, then `then(result)` on the gateway thread.
  template <typename W, typename K>
  void StoreThen(W work, K then) {
    boost::asio::post(store_io_, [this, work = std::move(work), then = std::move(then)]() mutable {
      auto result = std::make_shared<std::invoke_result_t<W&, Store&>>(work(*store_));
      boost::asio::post(io_, [then = std::move(then), result]() mutable { then(std::move(*result)); });
    });
  }
  template <typename W>
  void OnStore(W work) {
    boost::asio::post(store_io_, [this, work = std::move(work)]() mutable { work(*store_); });
  }

  // ingest
  void WaitRead(size_t index);
  void Drain(size_t index);
  void HandleDatagram(const ReceivedDatagram& d, int64_t now_ns);
  void Drop(DropReason r);
  void HandleHello(const FrameHeader& h, const v1::Hello& hello, const ReceivedDatagram& d, int64_t now_ns);
  // A sealed frame no session opened: a handshake's proof, or a reason to ask for a Hello.
  void HandleUnsessioned(Device* dev, const FrameHeader& h, const ReceivedDatagram& d, RejectReason why,
                         int64_t now_ns);
  void HandleProof(const PendingHandshake& hs, const FrameHeader& h, size_t payload_size, const PeerAddress& from,
                   int64_t now_ns);
  void SendChallenge(uint64_t device_id, const HandshakeNonces* nonces, const ReceivedDatagram& cause);
  void PendingHelloStored(const DeviceHello& hello, const PendingHandshake& hs, uint64_t proof_counter,
                          const PeerAddress& from, Result<DeviceUpsert> up);
  void AfterPendingHello(Device& dev);
  void HandleItems(Device& dev, int64_t rx_ns, int64_t now_ns);
  void HandleRangeReport(Device& dev, const v1::RangeReport& r, int64_t rx_ns);
  void HandlePositionReport(Device& dev, const v1::PositionReport& r, int64_t rx_ns);
  void HandleConfigAck(Device& dev, const v1::ConfigAck& ack, int64_t now_ns);
  void HandleHeartbeat(Device& dev, const v1::Heartbeat& hb, int64_t now_ns);
  void HandleCommandAck(Device& dev, const v1::CommandAck& ack);
  // sessions and enrollment
  void EstablishSession(Device& dev, const PendingHandshake& hs, uint64_t proof_counter, const PeerAddress& from);
  bool AutoApproveAllowed(uint64_t id, int64_t now_ns);
  void Approve(uint64_t id, std::optional<DeviceRole> role, Done done);
  void Reject(uint64_t id, Done done);
  Result<ControlReply> Command(uint64_t id, BoardCommand command, uint32_t duration_ms);
  void SendWelcome(Device& dev, v1::EnrollmentResult result);
  bool SendDownlink(Device& dev, const v1::Downlink& msg);
  // config
  void ApplyAnchorEdit(const AnchorEdit& e, Done done);
  void ApplyAnchorDelete(const std::string& id, Done done);
  void ApplySiteSettings(const std::string& json, Done done);
  void ApplyAnchorTable();                  // survey cache + approved boards -> estimator anchors
  // The approved board a survey row names, if the row takes part (values within the anchor limits).
  const Device* AnchorBoard(const AnchorRecord& a) const;
  bool BuildConfig(const SiteSettings& site, ConfigCandidate* out) const;  // false: same as the current revision
  void AdoptRevision(int64_t revision, ConfigCandidate&& c);  // current revision; push
  void RebuildConfig(Done done);            // new revision (store thread) if the config changed
  void StartPush(Device& dev, int64_t now_ns);
  void SendPush(Device& dev);
  void EnsurePushes(int64_t now_ns);
  uint32_t SlotOf(const Device& dev) const;
  // housekeeping
  void ArmTick();
  void Tick();
  void PostHistory(int64_t now_ns, bool force);
  void AppendHistory(uint64_t tag, int64_t t_ns, PositionSource source, const Vector3& p, const Matrix3& cov);
  void RefreshMetrics();
  void RegisterMetrics();

  GatewayOptions options_;
  KeyPair key_;
  MetricsRegistry* metrics_;
  PositionHub* hub_;
  std::atomic<int> enroll_mode_;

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
  std::deque<std::function<void(Done)>> control_queue_;
  bool control_busy_ = false;
  std::unordered_set<uint64_t> hello_in_flight_;  // new/pending boards whose Hello is being stored
  std::vector<PositionRecord> history_;
  std::vector<Touch> touches_;
  int64_t last_history_post_ns_ = 0;
  int64_t last_prune_ns_ = INT64_MIN / 2;  // first prune at the first batch
  std::atomic<uint32_t> history_retention_days_{30};
  std::atomic<uint32_t> history_batch_ms_{250};
  std::atomic<uint32_t> history_downsample_ms_{1000};
  std::atomic<uint32_t> history_downsample_after_hours_{24};
  UdpEndpoints udp_;
  SourceRateLimiter rate_limiter_;
  SourceRateLimiter hello_limiter_;
  FrameOpener hello_opener_{Direction::kUplink};  // for unsealed frames
  HandshakeTable handshakes_;
  std::unordered_map<uint64_t, Device> devices_;
  size_t pending_count_ = 0;
  std::unordered_set<uint64_t> pushing_;
  uint32_t last_command_id_ = 0;
  std::deque<int64_t> auto_approvals_ns_;   // times of the auto approvals of the last minute
  uint32_t auto_approvals_total_ = 0;
  int64_t auto_cap_logged_ns_ = INT64_MIN / 2;

  ServerEstimator estimator_;
  SiteSettings site_;
  std::vector<AnchorRecord> anchors_;       // survey, by id
  v1::ConfigPush site_config_;
  std::string site_config_bytes_;
  int64_t revision_ = 0;

  // reused per datagram
  std::array<ReceivedDatagram, UdpEndpoints::kBatch> batch_{};
  std::array<uint8_t, kMaxDatagramBytes> payload_{};
  std::array<uint8_t, kMaxDatagramBytes> tx_payload_{};
  std::array<uint8_t, kMaxDatagramBytes> tx_frame_{};
  v1::Uplink uplink_;
  v1::Downlink downlink_;
  std::vector<ServerRange> ranges_;
  PositionUpdate update_;

  // metrics
  Counter* packets_ = nullptr;
  Counter* bytes_ = nullptr;
  std::array<Counter*, size_t(DropReason::kCount)> drops_{};
  Counter* ranges_metric_ = nullptr;
  Counter* position_reports_ = nullptr;
  Counter* pushes_sent_ = nullptr;
  Counter* acks_ = nullptr;
  Counter* refused_ = nullptr;
  Counter* cross_events_ = nullptr;
  Counter* commands_sent_ = nullptr;
  Counter* challenges_sent_ = nullptr;
  Counter* hello_requests_sent_ = nullptr;
  Counter* sessions_established_ = nullptr;
  Counter* answers_suppressed_ = nullptr;
  Counter* auto_approvals_ = nullptr;
  Counter* auto_approvals_capped_ = nullptr;
  std::array<Counter*, 4> command_acks_{};  // by CommandResult (unspecified, done, rejected, unsupported)
  Histogram* estimator_latency_ = nullptr;
  Gauge* lagging_ = nullptr;
  Gauge* refused_devices_ = nullptr;
  Gauge* revision_metric_ = nullptr;
  std::array<Gauge*, 3> devices_by_state_{};
  std::atomic<double> tracked_tags_{0};
};

}  // namespace uwb
