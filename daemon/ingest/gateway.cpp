// Gateway: life cycle, ingest loop and uplink dispatch. Enrollment and config push are in
// gateway_devices.cpp, snapshots and metrics in gateway_status.cpp.
#include "daemon/ingest/gateway.h"

#include <spdlog/spdlog.h>

#include <boost/asio/post.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <nlohmann/json.hpp>

#include "core/protocol/protocol_init.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/store/survey_csv.h"

namespace uwb {
namespace {

int64_t MonoNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

constexpr const char* kSiteKey = "site";

}  // namespace

const char* DropReasonName(DropReason r) {
  switch (r) {
    case DropReason::kTooLarge: return "too_large";
    case DropReason::kTruncated: return "truncated";
    case DropReason::kBadMagic: return "bad_magic";
    case DropReason::kBadVersion: return "bad_version";
    case DropReason::kBadFlags: return "bad_flags";
    case DropReason::kWrongDirection: return "wrong_direction";
    case DropReason::kWrongDevice: return "wrong_device";
    case DropReason::kUnsealedNotHello: return "unsealed_not_hello";
    case DropReason::kNoSession: return "no_session";
    case DropReason::kReplayed: return "replayed";
    case DropReason::kAuthFailed: return "auth_failed";
    case DropReason::kUnknownDevice: return "unknown_device";
    case DropReason::kRejectedDevice: return "rejected_device";
    case DropReason::kDecodeError: return "decode_error";
    case DropReason::kBadHello: return "bad_hello";
    case DropReason::kKeyMismatch: return "key_mismatch";
    case DropReason::kRateLimited: return "rate_limited";
    case DropReason::kHelloRateLimited: return "hello_rate_limited";
    case DropReason::kPendingLimit: return "pending_limit";
    case DropReason::kStoreError: return "store_error";
    case DropReason::kBadProof: return "bad_proof";
    case DropReason::kNotApproved: return "not_approved";
    case DropReason::kCount: break;
  }
  return "unknown";
}

Gateway::Gateway(GatewayOptions options, const KeyPair& gateway_key, MetricsRegistry* metrics, PositionHub* hub)
    : options_(std::move(options)),
      key_(gateway_key),
      metrics_(metrics),
      hub_(hub),
      enroll_mode_(static_cast<int>(options_.enroll)),
      tick_timer_(io_),
      rate_limiter_(options_.rate_limit),
      hello_limiter_(options_.hello_rate_limit) {
  SetHistoryOptions(options_.history_retention_days, options_.history_batch_ms, options_.history_downsample_ms,
                    options_.history_downsample_after_hours);
  ranges_.reserve(64);
  history_.reserve(1024);
  RegisterMetrics();
}

Gateway::~Gateway() {
  Stop();
  WipeKey(&key_.secret_key);
}

void Gateway::SetEnrollMode(EnrollMode mode) { enroll_mode_ = static_cast<int>(mode); }

void Gateway::SetHistoryOptions(uint32_t retention_days, uint32_t batch_ms, uint32_t downsample_ms,
                                uint32_t downsample_after_hours) {
  history_retention_days_ = retention_days;
  history_batch_ms_ = std::max<uint32_t>(1, batch_ms);
  history_downsample_ms_ = downsample_ms;
  history_downsample_after_hours_ = downsample_after_hours;
}

uint64_t Gateway::dropped(DropReason r) const { return drops_[size_t(r)]->value(); }

void Gateway::Drop(DropReason r) { drops_[size_t(r)]->Increment(); }

bool Gateway::Start(std::string* error) {
  if (!ProtocolInit().ok()) {
    *error = "libsodium cannot initialise";
    return false;
  }
  auto opened = Store::Open(options_.state_dir + "/uwbd.db");
  if (!opened.ok()) {
    *error = "store: " + opened.status().ToString();
    return false;
  }
  store_ = std::move(opened).value();

  if (!options_.survey.empty()) {
    auto rows = LoadSurveyCsvFile(options_.survey);
    if (!rows.ok()) {
      *error = "survey: " + rows.status().ToString();
      return false;
    }
    auto report = store_->ImportSurvey(*rows, SurveyImportMode::kAddMissingOnly, "uwbd --survey");
    if (!report.ok()) {
      *error = "survey: " + report.status().ToString();
      return false;
    }
    spdlog::info("survey {}: {} anchors added, {} kept as edited", options_.survey, report->added.size(),
                 report->kept_existing.size());
  }
  if (auto s = store_->GetSetting(kSiteKey); s.ok()) {
    if (const Status st = SiteSettingsFromJson(s->value_json, &site_); !st.ok()) {
      spdlog::warn("stored site settings ignored: {}", st.message());
    }
  }
  estimator_.SetFilterSettings(site_.filter);

  auto devices = store_->ListDevices();
  if (!devices.ok()) {
    *error = "store: " + devices.status().ToString();
    return false;
  }
  uint64_t seed = 0x9E3779B97F4A7C15ull;
  for (DeviceRecord& r : *devices) {
    Device dev;
    dev.backoff = RetryBackoff(options_.backoff, seed ^ r.device_id);
    if (r.last_config_result == ConfigOutcome::kRefused && r.last_result_revision) {
      dev.refused_revision = *r.last_result_revision;
    }
    if (r.state == DeviceState::kPending) ++pending_count_;
    dev.record = std::move(r);
    devices_.emplace(dev.record.device_id, std::move(dev));
  }
  if (auto latest = store_->LatestConfigRevision(); latest.ok()) {
    revision_ = latest->revision;
    site_config_bytes_.assign(latest->config.begin(), latest->config.end());
    site_config_.ParseFromString(site_config_bytes_);
  }
  auto anchors = store_->ListAnchors();
  if (!anchors.ok()) {
    *error = "store: " + anchors.status().ToString();
    return false;
  }
  anchors_ = std::move(anchors).value();
  ApplyAnchorTable();
  if (ConfigCandidate c; BuildConfig(site_, &c)) {
    auto rev = store_->CreateConfigRevision(
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(c.bytes.data()), c.bytes.size()), c.summary, "uwbd",
        "site change");
    if (!rev.ok()) {
      *error = "store: " + rev.status().ToString();
      return false;
    }
    AdoptRevision(*rev, std::move(c));
  }

  if (const Status st = udp_.Open(options_.bind, options_.udp_port); !st.ok()) {
    *error = "udp " + options_.bind + ":" + std::to_string(options_.udp_port) + ": " + st.message();
    return false;
  }
  for (int fd : udp_.fds()) {
    descriptors_.push_back(std::make_unique<boost::asio::posix::stream_descriptor>(io_, fd));
  }
  spdlog::info("udp listening on {} port {} ({} socket{}), {} devices, {} anchors, config revision {}",
               options_.bind, udp_.port(), udp_.fds().size(), udp_.fds().size() == 1 ? "" : "s", devices_.size(),
               anchors_.size(), revision_);
  RefreshMetrics();
  for (size_t i = 0; i < descriptors_.size(); ++i) WaitRead(i);
  ArmTick();
  // From here on the store belongs to the store thread.
  store_work_ = std::make_unique<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>>(
      store_io_.get_executor());
  store_thread_ = std::thread([this] { store_io_.run(); });
  work_ = std::make_unique<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>>(
      io_.get_executor());
  started_ = true;
  thread_ = std::thread([this] { io_.run(); });
  return true;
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
    // The gateway thread is gone: hand its last state to the store thread, let that drain its
    // queue (everything posted so far runs) and end.
    PostHistory(MonoNs(), true);
    store_work_.reset();
    if (store_thread_.joinable()) store_thread_.join();
  }
  if (store_) {
    if (auto st = store_->FlushPositions(); !st.ok()) spdlog::warn("store flush: {}", st.ToString());
    store_.reset();
  }
}

// ---- ingest ----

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
    const int64_t now = MonoNs();
    for (size_t i = 0; i < n; ++i) HandleDatagram(batch_[i], now);
    if (n < UdpEndpoints::kBatch) return;
  }
}

void Gateway::HandleDatagram(const ReceivedDatagram& d, int64_t now_ns) {
  packets_->Increment();
  bytes_->Increment(d.bytes.size());
  if (!rate_limiter_.Allow(d.from.key(), now_ns)) return Drop(DropReason::kRateLimited);
  if (d.truncated) return Drop(DropReason::kTooLarge);
  FrameHeader header;
  switch (ParseFrameHeader(d.bytes, &header)) {
    case HeaderError::kNone: break;
    case HeaderError::kTruncated: return Drop(DropReason::kTruncated);
    case HeaderError::kBadMagic: return Drop(DropReason::kBadMagic);
    case HeaderError::kBadVersion: return Drop(DropReason::kBadVersion);
  }
  auto it = devices_.find(header.device_id);
  Device* dev = it == devices_.end() ? nullptr : &it->second;
  if (!header.sealed()) {
    const OpenedFrame f = hello_opener_.Open(d.bytes, payload_);
    if (!f.ok()) return Drop(static_cast<DropReason>(f.reason));
    if (!uplink_.ParseFromArray(payload_.data(), static_cast<int>(f.payload_size))) {
      return Drop(DropReason::kDecodeError);
    }
    if (uplink_.items_size() == 0) return Drop(DropReason::kBadHello);
    for (const v1::UplinkMessage& m : uplink_.items()) {
      if (m.item_case() != v1::UplinkMessage::kHello) return Drop(DropReason::kUnsealedNotHello);
    }
    if (!hello_limiter_.Allow(d.from.key(), now_ns)) return Drop(DropReason::kHelloRateLimited);
    HandleHello(header, uplink_.items(0).hello(), d, now_ns);
    return;
  }
  if (dev == nullptr || !dev->session) {
    // Classify as the session-less intake does (flags, direction, size), then try the handshakes.
    const OpenedFrame f = hello_opener_.Open(d.bytes, payload_);
    if (f.reason != RejectReason::kNoSession) return Drop(static_cast<DropReason>(f.reason));
    return HandleUnsessioned(dev, header, d, RejectReason::kNoSession, now_ns);
  }
  const OpenedFrame f = dev->opener.Open(d.bytes, payload_);
  if (!f.ok()) {
    // A rebooted board proves a new session while the old one is still installed.
    if (f.reason == RejectReason::kAuthFailed || f.reason == RejectReason::kReplayed) {
      return HandleUnsessioned(dev, header, d, f.reason, now_ns);
    }
    return Drop(static_cast<DropReason>(f.reason));
  }
  if (!uplink_.ParseFromArray(payload_.data(), static_cast<int>(f.payload_size))) {
    return Drop(DropReason::kDecodeError);
  }
  // Authenticated and fresh under the device's session: the only thing that moves its endpoint.
  if (!(dev->endpoint == d.from)) dev->endpoint = d.from;
  if (dev->record.state != DeviceState::kApproved) {  // a pending board's session carries no data
    for (const v1::UplinkMessage& m : uplink_.items()) {
      if (m.item_case() != v1::UplinkMessage::kHello) return Drop(DropReason::kNotApproved);
    }
    return;
  }
  HandleItems(*dev, d.rx_realtime_ns, now_ns);
}

void Gateway::HandleItems(Device& dev, int64_t rx_ns, int64_t now_ns) {
  if (now_ns - dev.last_touch_ns > 1'000'000'000) {
    dev.last_touch_ns = now_ns;
    touches_.push_back(Touch{dev.record.device_id, rx_ns / 1'000'000, std::nullopt});
    dev.record.last_seen_ms = rx_ns / 1'000'000;
  }
  for (const v1::UplinkMessage& m : uplink_.items()) {
    switch (m.item_case()) {
      case v1::UplinkMessage::kRangeReport: HandleRangeReport(dev, m.range_report(), rx_ns); break;
      case v1::UplinkMessage::kPositionReport: HandlePositionReport(dev, m.position_report(), rx_ns); break;
      case v1::UplinkMessage::kConfigAck: HandleConfigAck(dev, m.config_ack(), now_ns); break;
      case v1::UplinkMessage::kHeartbeat: HandleHeartbeat(dev, m.heartbeat(), now_ns); break;
      case v1::UplinkMessage::kCommandAck: HandleCommandAck(dev, m.command_ack()); break;
      default: break;  // Hello inside a sealed frame, OTA status: nothing to do yet
    }
  }
}

void Gateway::HandleRangeReport(Device& dev, const v1::RangeReport& r, int64_t rx_ns) {
  if (dev.record.role != DeviceRole::kTag) return;
  const auto t0 = std::chrono::steady_clock::now();
  ranges_.clear();
  for (const v1::RangeMeasurement& m : r.measurements()) {
    if (m.status() != v1::RANGE_STATUS_OK && m.status() != v1::RANGE_STATUS_NLOS_SUSPECTED) continue;
    if (m.anchor_id() == 0 || m.anchor_id() >= 0xFFFF) continue;
    ServerRange s;
    s.anchor_short_address = static_cast<uint16_t>(m.anchor_id());
    s.range_m = m.range_m();
    s.rx_minus_fp_db = (m.rx_dbm() != 0 || m.fp_dbm() != 0) ? Scalar(m.rx_dbm() - m.fp_dbm()) : Scalar(0) / Scalar(0);
    ranges_.push_back(s);
  }
  ranges_metric_->Increment(ranges_.size());
  estimator_.OnRanges(dev.record.device_id, static_cast<int64_t>(r.board_timestamp_ns()), rx_ns, ranges_, &update_);
  estimator_latency_->Observe(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  hub_->Publish(update_);
  if (update_.server.valid) {
    AppendHistory(dev.record.device_id, update_.t_ns, PositionSource::kServer, update_.server.position_m,
                  update_.server.covariance_m2);
  }
}

void Gateway::HandlePositionReport(Device& dev, const v1::PositionReport& r, int64_t rx_ns) {
  if (dev.record.role != DeviceRole::kTag) return;
  position_reports_->Increment();
  TagReport t;
  t.board_t_ns = static_cast<int64_t>(r.timestamp_ns());
  t.position_m = Vector3(r.x_m(), r.y_m(), r.z_m());
  Matrix3& c = t.covariance_m2;
  c << r.cov_xx(), r.cov_xy(), r.cov_xz(), r.cov_xy(), r.cov_yy(), r.cov_yz(), r.cov_xz(), r.cov_yz(), r.cov_zz();
  if (!t.position_m.allFinite() || !c.allFinite()) return;
  const bool changed = estimator_.OnTagReport(dev.record.device_id, t, rx_ns, &update_);
  AppendHistory(dev.record.device_id, rx_ns, PositionSource::kTag, t.position_m, c);
  if (changed) {
    cross_events_->Increment();
    spdlog::info("tag {:#018x} cross-check now {} (discrepancy {:.2f} m, {:.1f} sigma)", dev.record.device_id,
                 CrossCheckStateName(update_.cross_check), update_.discrepancy_m, update_.discrepancy_normalised);
    hub_->Publish(update_);
  }
}

// ---- housekeeping ----

void Gateway::ArmTick() {
  tick_timer_.expires_after(std::chrono::milliseconds(50));
  tick_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec) return;
    Tick();
    ArmTick();
  });
}

void Gateway::Tick() {
  const int64_t now = MonoNs();
  PostHistory(now, false);
  // Config retransmissions.
  for (auto it = pushing_.begin(); it != pushing_.end();) {
    auto d = devices_.find(*it);
    if (d == devices_.end() || !d->second.backoff.active()) {
      it = pushing_.erase(it);
      continue;
    }
    Device& dev = d->second;
    if (dev.backoff.due(now)) {
      SendPush(dev);
      dev.backoff.Retried(now);
    }
    ++it;
  }
  static thread_local int64_t last_slow = 0;
  if (now - last_slow < 200'000'000) return;
  last_slow = now;
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  const int64_t real_ns = int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  estimator_.Tick(real_ns, [this](uint64_t tag, const PositionUpdate& u) {
    cross_events_->Increment();
    spdlog::info("tag {:#018x} cross-check now {}", tag, CrossCheckStateName(u.cross_check));
    hub_->Publish(u);
  });
  handshakes_.Expire(now);
  RefreshMetrics();
}

void Gateway::AppendHistory(uint64_t tag, int64_t t_ns, PositionSource source, const Vector3& p, const Matrix3& cov) {
  if (!p.allFinite() || !cov.allFinite()) return;
  PositionRecord r;
  r.tag_id = tag;
  r.t_ns = t_ns;
  r.source = source;
  r.x_m = double(p.x());
  r.y_m = double(p.y());
  r.z_m = double(p.z());
  r.cov_m2 = {double(cov(0, 0)), double(cov(0, 1)), double(cov(0, 2)), double(cov(1, 1)), double(cov(1, 2)),
              double(cov(2, 2))};
  // Quality: the horizontal 1-sigma position uncertainty, metres.
  r.quality = std::sqrt(std::max(0.0, r.cov_m2[0] + r.cov_m2[3]));
  history_.push_back(r);
}

void Gateway::PostHistory(int64_t now_ns, bool force) {
  if (!force && now_ns - last_history_post_ns_ < int64_t(history_batch_ms_.load()) * 1'000'000) return;
  last_history_post_ns_ = now_ns;
  HistoryPolicy policy;
  if (const uint32_t days = history_retention_days_.load(); days > 0) policy.retention_days = int(days);
  if (const uint32_t ms = history_downsample_ms_.load(); ms > 0) {
    policy.downsample_interval_ms = int64_t(ms);
    policy.downsample_older_than_ms = int64_t(history_downsample_after_hours_.load()) * 3'600'000;
  }
  const bool prune = !force && (policy.retention_days || policy.downsample_interval_ms) &&
                     now_ns - last_prune_ns_ > 600'000'000'000;
  if (prune) last_prune_ns_ = now_ns;
  if (history_.empty() && touches_.empty() && !prune) return;
  struct Batch {
    std::vector<PositionRecord> samples;
    std::vector<Touch> touches;
  };
  auto batch = std::make_shared<Batch>();
  batch->samples.swap(history_);
  batch->touches.swap(touches_);
  history_.reserve(batch->samples.capacity());
  OnStore([batch, prune, policy](Store& s) {
    for (Touch& t : batch->touches) s.TouchDevice(t.device_id, t.seen_at_ms, std::move(t.firmware_version));
    if (!batch->samples.empty()) {
      if (auto st = s.AppendPositions(batch->samples); !st.ok()) spdlog::warn("position history: {}", st.ToString());
    }
    if (auto st = s.FlushPositions(); !st.ok()) spdlog::warn("position history flush: {}", st.ToString());
    if (prune) {
      timespec ts{};
      clock_gettime(CLOCK_REALTIME, &ts);
      auto r = s.PruneHistory(policy, int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec);
      if (!r.ok()) {
        spdlog::warn("position history retention: {}", r.status().ToString());
      } else if (r->deleted_by_retention > 0 || r->deleted_by_downsampling > 0) {
        spdlog::info("position history: {} samples older than {} days deleted, {} thinned by downsampling",
                     r->deleted_by_retention, policy.retention_days.value_or(0), r->deleted_by_downsampling);
      }
    }
  });
}

}  // namespace uwb
