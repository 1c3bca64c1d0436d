#include "daemon/mqtt/mqtt_publisher.h"

#include <mosquitto.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <spdlog/spdlog.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <nlohmann/json.hpp>
#include <unordered_map>

#include "daemon/hub/position_hub.h"
#include "daemon/mqtt/mqtt_device_ota.h"
#include "daemon/mqtt/mqtt_devices.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {

using SteadyClock = std::chrono::steady_clock;

struct MqttPublisher::Shared {
  std::atomic<MqttState> state{MqttState::kStopped};
  std::atomic<bool> stop{false};
  mutable std::mutex mu;
  std::string last_error;  // guarded by mu
  std::atomic<uint64_t> published{0};
  std::atomic<uint64_t> outstanding{0};
  std::atomic<uint64_t> dropped_total{0};
  std::atomic<uint64_t> thread_slice_ns{0};
  // Metrics (null without a registry).
  Counter* published_metric = nullptr;
  Counter* drop_queue = nullptr;
  Counter* drop_disconnected = nullptr;
  Counter* drop_slow = nullptr;
  Counter* drop_error = nullptr;
  Counter* skipped_rate = nullptr;
  Counter* connects_ok = nullptr;
  Counter* connects_refused = nullptr;
  Counter* connects_failed = nullptr;
  // Loop-thread state.
  bool connected = false;     // CONNACK accepted, session usable
  bool have_socket = false;   // a connect is under way or done
  bool refused = false;       // the last CONNACK refused
  std::chrono::milliseconds backoff{500};
  SteadyClock::time_point next_attempt{};
  // Device snapshots (OfferDevices -> loop thread), guarded by mu.
  bool devices_pending = false;
  std::vector<DeviceRecord> devices;
  int64_t devices_now_ms = 0;
  std::unordered_map<uint64_t, DeviceOtaStatus> devices_ota;
  // OTA statuses (OfferDeviceOta -> loop thread) in arrival order per board, guarded by mu.
  std::unordered_map<uint64_t, std::vector<DeviceOtaStatus>> ota_updates;
  std::unordered_map<uint64_t, DeviceRecord> ota_records;  // records that came with OTA statuses
  std::unordered_set<uint64_t> known_devices;              // KnowsDevice
  bool republish_devices = false;  // loop thread: after each connect
  std::string status_topic;
  std::string online_payload;
  int qos = 0;

  void SetError(std::string e) {
    std::lock_guard<std::mutex> lock(mu);
    last_error = std::move(e);
  }
  void Drop(Counter* c) {
    dropped_total.fetch_add(1, std::memory_order_relaxed);
    if (c != nullptr) c->Increment();
  }
  void ScheduleRetry() {
    next_attempt = SteadyClock::now() + backoff;
    backoff = std::min<std::chrono::milliseconds>(backoff * 2, std::chrono::seconds(30));
  }
};

namespace {

void InitLibOnce() {
  static std::once_flag once;
  std::call_once(once, [] { mosquitto_lib_init(); });
}

MqttPublisher::Shared* SharedOf(void* obj) { return static_cast<MqttPublisher::Shared*>(obj); }

void OnConnect(struct mosquitto* mosq, void* obj, int rc) {
  MqttPublisher::Shared* s = SharedOf(obj);
  if (rc != 0) {
    s->refused = true;
    s->connected = false;
    s->state = MqttState::kRefused;
    s->SetError(std::string("broker refused the connection: ") + mosquitto_connack_string(rc));
    if (s->connects_refused != nullptr) s->connects_refused->Increment();
    spdlog::warn("mqtt: {}", mosquitto_connack_string(rc));
    return;
  }
  s->refused = false;
  s->connected = true;
  s->backoff = std::chrono::milliseconds(500);
  s->state = MqttState::kConnected;
  s->SetError("");
  s->republish_devices = true;
  if (s->connects_ok != nullptr) s->connects_ok->Increment();
  int mid = 0;
  if (mosquitto_publish(mosq, &mid, s->status_topic.c_str(), static_cast<int>(s->online_payload.size()),
                        s->online_payload.data(), 1, true) == MOSQ_ERR_SUCCESS) {
    s->outstanding.fetch_add(1);
  }
  spdlog::info("mqtt: connected");
}

void OnDisconnect(struct mosquitto*, void* obj, int rc) {
  MqttPublisher::Shared* s = SharedOf(obj);
  const bool was_connected = s->connected;
  s->connected = false;
  s->have_socket = false;
  s->outstanding = 0;  // a clean session: the broker forgets unacknowledged messages too
  if (s->stop.load()) return;
  if (!s->refused) {
    s->state = MqttState::kDisconnected;
    if (rc != 0) s->SetError(was_connected ? "connection lost" : "connection failed");
  }
  s->ScheduleRetry();
  if (was_connected) spdlog::warn("mqtt: connection lost; reconnecting with backoff");
}

void OnPublish(struct mosquitto*, void* obj, int) {
  MqttPublisher::Shared* s = SharedOf(obj);
  uint64_t o = s->outstanding.load();
  while (o > 0 && !s->outstanding.compare_exchange_weak(o, o - 1)) {
  }
  s->published.fetch_add(1, std::memory_order_relaxed);
  if (s->published_metric != nullptr) s->published_metric->Increment();
}

// Linux's struct sched_attr (SCHED_ATTR_SIZE_VER0; glibc 2.36 has no wrapper).
struct SchedAttr {
  uint32_t size = sizeof(SchedAttr);
  uint32_t policy = 0;  // SCHED_OTHER
  uint64_t flags = 0;
  int32_t nice = 0;
  uint32_t priority = 0;
  uint64_t runtime = 0;  // SCHED_OTHER since Linux 6.12: the EEVDF time slice (ns, 0.1..100 ms)
  uint64_t deadline = 0;
  uint64_t period = 0;
};
static_assert(sizeof(SchedAttr) == 48);

// Asks for an EEVDF time slice of `slice_ns` for the calling thread, keeping its policy and nice
// (unprivileged). Only for the fair policies (SCHED_OTHER, SCHED_BATCH); an RT or idle thread is
// left alone. Returns the slice the kernel reports back, 0 where it has none (before Linux 6.12 the
// field is ignored for fair threads, or the call is refused).
uint64_t SetThreadSlice(uint64_t slice_ns) {
  constexpr uint32_t kSchedOther = 0, kSchedBatch = 3;
  const auto tid = static_cast<pid_t>(::syscall(SYS_gettid));
  SchedAttr a;
  if (::syscall(SYS_sched_getattr, tid, &a, sizeof a, 0) != 0) return 0;
  if (a.policy != kSchedOther && a.policy != kSchedBatch) return 0;
  a.size = sizeof a;
  a.runtime = slice_ns;
  if (::syscall(SYS_sched_setattr, tid, &a, 0) != 0) return 0;
  SchedAttr back;
  if (::syscall(SYS_sched_getattr, tid, &back, sizeof back, 0) != 0) return 0;
  return back.runtime;
}

// TCP_CORK on the client socket (false if the socket is not TCP or refuses it).
bool SetCork(int fd, bool on) {
  const int v = on ? 1 : 0;
  return ::setsockopt(fd, IPPROTO_TCP, TCP_CORK, &v, sizeof v) == 0;
}

}  // namespace

const char* MqttStateName(MqttState s) {
  switch (s) {
    case MqttState::kStopped: return "stopped";
    case MqttState::kConnecting: return "connecting";
    case MqttState::kConnected: return "connected";
    case MqttState::kDisconnected: return "disconnected";
    case MqttState::kRefused: return "refused";
  }
  return "unknown";
}

MqttPublisher::MqttPublisher(MqttOptions options, PositionHub* hub, MetricsRegistry* metrics)
    : options_(std::move(options)), hub_(hub), shared_(std::make_shared<Shared>()) {
  if (metrics == nullptr) return;
  Shared& s = *shared_;
  s.published_metric = &metrics->AddCounter("uwbd_mqtt_published_total",
                                            "MQTT messages written to the broker (QoS 0) or acknowledged by it.");
  auto& drops = metrics->AddCounterFamily(
      "uwbd_mqtt_dropped_total",
      "MQTT messages dropped: queue_full (hub->MQTT queue overflowed), disconnected (no broker session), "
      "broker_slow (too many unacknowledged), error (rejected by libmosquitto).",
      {"reason"});
  s.drop_queue = &drops.WithLabels({"queue_full"});
  s.drop_disconnected = &drops.WithLabels({"disconnected"});
  s.drop_slow = &drops.WithLabels({"broker_slow"});
  s.drop_error = &drops.WithLabels({"error"});
  s.skipped_rate = &metrics->AddCounter("uwbd_mqtt_rate_limited_total",
                                        "Position updates not published because of mqtt_tag_rate_limit_hz.");
  auto& connects = metrics->AddCounterFamily("uwbd_mqtt_connects_total", "MQTT connection attempts by result.",
                                             {"result"});
  s.connects_ok = &connects.WithLabels({"ok"});
  s.connects_refused = &connects.WithLabels({"refused"});
  s.connects_failed = &connects.WithLabels({"failed"});
  std::weak_ptr<Shared> weak = shared_;
  metrics->AddGaugeCallback("uwbd_mqtt_connected", "1 while the MQTT publisher has a broker session, else 0.",
                            [weak] {
                              auto p = weak.lock();
                              return p && p->state.load() == MqttState::kConnected ? 1.0 : 0.0;
                            });
}

MqttPublisher::~MqttPublisher() {
  Stop();
  // Closed only here: OfferDevices (store thread) may still write to it after Stop().
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

void MqttPublisher::OfferDevices(std::vector<DeviceRecord> devices, int64_t now_ms,
                                 std::unordered_map<uint64_t, DeviceOtaStatus> ota) {
  {
    std::lock_guard<std::mutex> lock(shared_->mu);
    for (const DeviceRecord& d : devices) shared_->known_devices.insert(d.device_id);
    shared_->devices = std::move(devices);
    shared_->devices_now_ms = now_ms;
    shared_->devices_ota = std::move(ota);
    shared_->devices_pending = true;
  }
  if (wake_fd_ >= 0) {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
  }
}

bool MqttPublisher::KnowsDevice(uint64_t device_id) const {
  std::lock_guard<std::mutex> lock(shared_->mu);
  return shared_->known_devices.count(device_id) != 0;
}

void MqttPublisher::OfferDeviceOta(uint64_t device_id, const DeviceOtaStatus& status,
                                   std::optional<DeviceRecord> record) {
  // At most this many statuses wait per board; more than that (the MQTT thread stalled) drops the
  // oldest.
  constexpr size_t kMaxPerBoard = 32;
  {
    std::lock_guard<std::mutex> lock(shared_->mu);
    if (record) {
      shared_->known_devices.insert(device_id);
      shared_->ota_records[device_id] = std::move(*record);
    }
    std::vector<DeviceOtaStatus>& q = shared_->ota_updates[device_id];
    if (!q.empty() && MqttOtaProgressOnly(q.back(), status)) {
      q.back() = status;  // progress only (or nothing new): the newer one replaces it
    } else {
      if (q.size() >= kMaxPerBoard) q.erase(q.begin());
      q.push_back(status);
    }
  }
  if (wake_fd_ >= 0) {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
  }
}

MqttState MqttPublisher::state() const { return shared_->state.load(); }
uint64_t MqttPublisher::published() const { return shared_->published.load(); }
uint64_t MqttPublisher::dropped() const { return shared_->dropped_total.load(); }
uint64_t MqttPublisher::thread_slice_ns() const { return shared_->thread_slice_ns.load(); }

std::string MqttPublisher::HealthJson() const {
  nlohmann::json j{{"state", MqttStateName(state())}, {"broker", options_.url}};
  {
    std::lock_guard<std::mutex> lock(shared_->mu);
    if (!shared_->last_error.empty()) j["last_error"] = shared_->last_error;
  }
  j["published"] = published();
  j["dropped"] = dropped();
  return j.dump();
}

Status MqttPublisher::Start() {
  if (thread_.joinable()) return Status::Ok();
  InitLibOnce();
  if (wake_fd_ < 0) wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) return Status(StatusCode::kInternal, std::string("mqtt: eventfd: ") + std::strerror(errno));
  shared_->stop = false;
  shared_->qos = options_.qos;
  shared_->status_topic = GatewayStatusTopic(options_.prefix);
  SubscriptionOptions so;
  so.capacity = options_.queue;
  so.name = "mqtt";
  so.on_ready = [fd = wake_fd_] {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(fd, &one, sizeof one);
  };
  sub_ = hub_->Subscribe(std::move(so));
  events_ = hub_->SubscribeEvents(256);
  shared_->state = MqttState::kConnecting;
  thread_ = std::thread([this] { Run(); });
  return Status::Ok();
}

void MqttPublisher::Stop() {
  if (!thread_.joinable()) return;
  shared_->stop = true;
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
  thread_.join();
  hub_->Unsubscribe(sub_);
  sub_.reset();
  hub_->UnsubscribeEvents(events_);
  events_.reset();
  shared_->state = MqttState::kStopped;
}

void MqttPublisher::Run() {
  Shared& s = *shared_;
  const MqttOptions& o = options_;
  // Never on the ingest path, for the CPU too: a lower priority than the ingest and estimator
  // threads, so that when the cores are short MQTT falls behind (drops, counted), not positioning.
  pthread_setname_np(pthread_self(), "uwbd-mqtt");
  // Relative to the daemon's own nice value (a uwbd started with Nice=-5 keeps the gap), at most 19.
  if (o.thread_nice != 0) {
    errno = 0;
    const int base = ::getpriority(PRIO_PROCESS, 0);
    const int nice = std::min(19, (errno == 0 ? base : 0) + o.thread_nice);
    if (::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), nice) != 0) {
      spdlog::warn("mqtt: cannot set the publisher thread's nice value to {}: {}", nice, std::strerror(errno));
    }
  }
  // The nice value sets the thread's CPU share when the cores are short; the slice when it runs
  // after a wake-up. A short slice (kThreadSliceNs) gives it an early EEVDF deadline: woken for an
  // update it runs within about one slice of the busy threads instead of waiting out several of
  // their default (0.7 ms x (1 + log2 cores)) slices, with the same share (docs/mqtt.md, latency).
  s.thread_slice_ns = SetThreadSlice(kThreadSliceNs);
  if (s.thread_slice_ns == 0) spdlog::debug("mqtt: no custom scheduler slice for the publisher thread (kernel < 6.12?)");
  struct mosquitto* mosq = mosquitto_new(o.client_id.c_str(), true, &s);
  if (mosq == nullptr) {
    s.SetError(std::string("mosquitto_new: ") + std::strerror(errno));
    s.state = MqttState::kDisconnected;
    while (!s.stop.load()) {
      pollfd p{wake_fd_, POLLIN, 0};
      ::poll(&p, 1, 1000);
      PositionUpdate u;
      while (sub_->TryPop(&u)) s.Drop(s.drop_disconnected);
    }
    return;
  }
  mosquitto_int_option(mosq, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
  // Small messages at a high rate: without TCP_NODELAY, Nagle + delayed ACK add tens of ms.
  mosquitto_int_option(mosq, MOSQ_OPT_TCP_NODELAY, 1);
  mosquitto_connect_callback_set(mosq, OnConnect);
  mosquitto_disconnect_callback_set(mosq, OnDisconnect);
  mosquitto_publish_callback_set(mosq, OnPublish);
  const std::string offline = GatewayStatusJson(o.site, false, o.version, 0);
  mosquitto_will_set(mosq, s.status_topic.c_str(), static_cast<int>(offline.size()), offline.data(), 1, true);
  if (!o.username.empty()) {
    mosquitto_username_pw_set(mosq, o.username.c_str(), o.password.empty() ? nullptr : o.password.c_str());
  }
  bool usable = true;
  if (o.tls) {
    const int rc = mosquitto_tls_set(mosq, o.ca_file.empty() ? nullptr : o.ca_file.c_str(),
                                     o.ca_file.empty() ? "/etc/ssl/certs" : nullptr,
                                     o.cert_file.empty() ? nullptr : o.cert_file.c_str(),
                                     o.key_file.empty() ? nullptr : o.key_file.c_str(), nullptr);
    if (rc != MOSQ_ERR_SUCCESS) {
      s.SetError(std::string("TLS setup failed (mqtt_ca_file / mqtt_cert_file / mqtt_key_file): ") +
                 mosquitto_strerror(rc));
      spdlog::error("mqtt: {}", s.last_error);
      usable = false;
    }
  }
  bool first = true;
  std::unordered_map<uint64_t, int64_t> last_sent_ns;          // per tag, steady ns (rate limit)
  std::unordered_map<uint64_t, CrossCheckState> last_cross;    // per tag (events)
  const int64_t min_interval_ns = o.tag_rate_limit_hz > 0 ? 1000000000LL / o.tag_rate_limit_hz : 0;
  uint64_t hub_dropped_seen = 0;

  // True when libmosquitto took the message.
  auto publish = [&](const std::string& topic, const std::string& payload, bool retain) {
    if (!s.connected) return s.Drop(s.drop_disconnected), false;
    if (s.outstanding.load() >= kMaxOutstanding) return s.Drop(s.drop_slow), false;
    const int rc = mosquitto_publish(mosq, nullptr, topic.c_str(), static_cast<int>(payload.size()), payload.data(),
                                     o.qos, retain);
    if (rc != MOSQ_ERR_SUCCESS) return s.Drop(s.drop_error), false;
    s.outstanding.fetch_add(1);
    return true;
  };
  // `popped_ns`: when it left the hub ring (CLOCK_REALTIME; only with a trace).
  auto handle = [&](const PositionUpdate& u, int64_t popped_ns) {
    const auto cross = last_cross.find(u.tag_device_id);
    if (cross == last_cross.end()) {
      last_cross.emplace(u.tag_device_id, u.cross_check);
    } else if (cross->second != u.cross_check) {
      if (o.layout == MqttTopicLayout::kNative) {
        publish(EventsTopic(o.prefix), CrossCheckEventJson(u, cross->second, o.site), false);
      }
      cross->second = u.cross_check;
    }
    if (!HasPosition(u)) return;
    if (min_interval_ns > 0) {
      const int64_t now = SteadyClock::now().time_since_epoch().count();
      auto [it, fresh] = last_sent_ns.try_emplace(u.tag_device_id, now);
      if (!fresh) {
        if (now - it->second < min_interval_ns) {
          if (s.skipped_rate != nullptr) s.skipped_rate->Increment();
          return;
        }
        it->second = now;
      }
    }
    const bool handed = o.layout == MqttTopicLayout::kPans
                            ? publish(PansLocationTopic(u.tag_device_id), PansLocationJson(u), false)
                            : publish(NativePositionTopic(o.prefix, u.tag_device_id), NativePositionJson(u, o.site), true);
    if (handed && trace_) trace_(u, popped_ns, SystemNowNs());
    if (o.layout == MqttTopicLayout::kPans) return;
    if (o.ranges && u.measurement_count > 0) {
      publish(NativeRangesTopic(o.prefix, u.tag_device_id), NativeRangesJson(u, o.site), false);
    }
  };

  std::unordered_map<uint64_t, DeviceRecord> last_devices;   // previous snapshot (events)
  std::unordered_map<uint64_t, std::string> device_published;  // status without last_seen, as published
  MqttOtaThrottle ota;                                         // the boards' OTA statuses, throttled
  std::unordered_map<uint64_t, DeviceRecord> ota_only_devices; // boards known from OTA statuses only
  bool have_snapshot = false;
  const auto wall_ms = [] {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  };
  // Publishes the board's status if it differs from what was published (last_seen aside).
  auto publish_status = [&](const DeviceRecord& d, int64_t now_ms) {
    const int64_t t = wall_ms();
    const DeviceOtaStatus* chosen = ota.Choose(d.device_id, t);
    const std::string status = DeviceStatusJson(d, now_ms, o.site, chosen);
    nlohmann::json key = nlohmann::json::parse(status);
    key.erase("last_seen");
    std::string k = key.dump();
    auto it = device_published.find(d.device_id);
    if (it == device_published.end() || it->second != k) {
      publish(DeviceStatusTopic(o.prefix, d.device_id), status, true);
      device_published[d.device_id] = std::move(k);
    }
    ota.Published(d.device_id, chosen, t);
  };
  auto handle_devices = [&] {
    std::vector<DeviceRecord> snap;
    std::unordered_map<uint64_t, DeviceOtaStatus> snap_ota;
    std::unordered_map<uint64_t, std::vector<DeviceOtaStatus>> updates;
    std::unordered_map<uint64_t, DeviceRecord> records;
    int64_t now_ms = 0;
    bool have_snap = false;
    {
      std::lock_guard<std::mutex> lock(s.mu);
      updates.swap(s.ota_updates);
      records.swap(s.ota_records);
      if (s.devices_pending || s.republish_devices) {
        have_snap = true;
        if (s.devices_pending) {
          snap = std::move(s.devices);
          snap_ota = std::move(s.devices_ota);
          s.devices.clear();
          s.devices_ota.clear();
          s.devices_pending = false;
        } else {
          for (const auto& [id, d] : last_devices) snap.push_back(d);
        }
      }
      now_ms = s.devices_now_ms;
    }
    const bool live = s.connected && o.layout == MqttTopicLayout::kNative;
    if (live && s.republish_devices) {
      device_published.clear();
      ota.ClearPublished();
      s.republish_devices = false;
    }
    // Boards no snapshot had yet: their records as the OTA statuses brought them (until a snapshot).
    for (auto& [id, r] : records) {
      if (last_devices.count(id) == 0) ota_only_devices[id] = std::move(r);
    }
    const auto record_of = [&](uint64_t id) -> const DeviceRecord* {
      if (const auto r = last_devices.find(id); r != last_devices.end()) return &r->second;
      if (const auto r = ota_only_devices.find(id); r != ota_only_devices.end()) return &r->second;
      return nullptr;
    };
    const int64_t status_now_ms = now_ms != 0 ? now_ms : wall_ms();
    // OTA statuses first, in order: every state change is published (when the board is known).
    for (const auto& [id, list] : updates) {
      const DeviceRecord* rec = record_of(id);
      for (const DeviceOtaStatus& u : list) {
        ota.Offer(id, u);
        if (live && rec != nullptr) publish_status(*rec, status_now_ms);
      }
    }
    // Progress held back by the throttle whose second has passed.
    if (live) {
      for (uint64_t id : ota.Due(wall_ms())) {
        if (const DeviceRecord* rec = record_of(id)) publish_status(*rec, status_now_ms);
      }
    }
    if (!have_snap) return;
    // The listener offers every status, so the snapshot's only fill in what came before it was set
    // (or a newer one); never an older one than an update already handled.
    for (const auto& [id, st] : snap_ota) {
      const DeviceOtaStatus* known = ota.latest(id);
      if (known == nullptr || st.updated_ms > known->updated_ms) ota.Offer(id, st);
    }
    if (!live) return;  // republished after the next connect
    for (const DeviceRecord& d : snap) {
      ota_only_devices.erase(d.device_id);
      publish_status(d, now_ms);
      if (have_snapshot) {
        const auto prev = last_devices.find(d.device_id);
        DeviceRecord before;
        before.device_id = d.device_id;
        for (const std::string& e : DeviceEvents(prev == last_devices.end() ? before : prev->second, d, now_ms, o.site)) {
          publish(EventsTopic(o.prefix), e, false);
        }
      }
      last_devices[d.device_id] = d;
    }
    have_snapshot = true;
  };

  auto online = [&] {
    s.online_payload = GatewayStatusJson(
        o.site, true, o.version, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                     std::chrono::system_clock::now().time_since_epoch()).count());
  };

  while (!s.stop.load()) {
    const auto now = SteadyClock::now();
    if (usable && !s.have_socket && now >= s.next_attempt) {
      online();
      s.refused = false;
      const int rc = first ? mosquitto_connect_async(mosq, o.host.c_str(), o.port, 30) : mosquitto_reconnect_async(mosq);
      if (rc == MOSQ_ERR_SUCCESS) {
        first = false;
        s.have_socket = true;
        if (s.state.load() != MqttState::kRefused) s.state = MqttState::kConnecting;
      } else {
        const std::string why = rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc);
        s.SetError("connect to " + o.host + ":" + std::to_string(o.port) + ": " + why);
        if (s.connects_failed != nullptr) s.connects_failed->Increment();
        s.state = MqttState::kDisconnected;
        s.ScheduleRetry();
      }
    }
    // Several updates waiting (the thread fell behind): one TCP segment for the batch instead of one
    // per message (TCP_CORK until the batch is written), so the broker and the loopback stack handle
    // them in one go and the thread catches up; a lone update still leaves at once (TCP_NODELAY).
    const int batch_fd = s.connected ? mosquitto_socket(mosq) : -1;
    bool corked = false;
    const auto cork = [&] {
      if (!corked && batch_fd >= 0) corked = SetCork(batch_fd, true);
    };
    if (sub_->size() > 1) cork();
    handle_devices();
    PositionUpdate u;
    for (int i = 0; i < 512 && sub_->TryPop(&u); ++i) {
      if (i == 1) cork();  // a second one was waiting behind the first
      handle(u, trace_ ? SystemNowNs() : 0);
    }
    HubEvent event;
    for (int i = 0; i < 64 && events_->TryPop(&event); ++i) {
      if (o.layout != MqttTopicLayout::kNative) continue;
      const std::string json = HubEventJson(event, o.site, SystemNowNs());
      if (!json.empty()) publish(EventsTopic(o.prefix), json, false);
    }
    if (corked && mosquitto_socket(mosq) == batch_fd) SetCork(batch_fd, false);  // flushes the batch
    if (const uint64_t d = sub_->dropped(); d != hub_dropped_seen) {
      for (; hub_dropped_seen < d; ++hub_dropped_seen) s.Drop(s.drop_queue);
    }
    pollfd fds[2];
    fds[0] = pollfd{wake_fd_, POLLIN, 0};
    const int sock = mosquitto_socket(mosq);
    nfds_t n = 1;
    if (s.have_socket && sock >= 0) {
      fds[1] = pollfd{sock, static_cast<short>(POLLIN | (mosquitto_want_write(mosq) ? POLLOUT : 0)), 0};
      n = 2;
    }
    int timeout_ms = 1000;
    if (!s.have_socket && usable) {
      const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(s.next_attempt - SteadyClock::now());
      timeout_ms = static_cast<int>(std::clamp<int64_t>(wait.count(), 0, 1000));
    }
    if (sub_->size() > 0) timeout_ms = 0;
    const int ready = ::poll(fds, n, timeout_ms);
    if (ready > 0 && (fds[0].revents & POLLIN) != 0) {
      uint64_t v;
      [[maybe_unused]] const ssize_t r = ::read(wake_fd_, &v, sizeof v);
    }
    if (n == 2) {
      int rc = MOSQ_ERR_SUCCESS;
      if ((fds[1].revents & (POLLIN | POLLERR | POLLHUP)) != 0) rc = mosquitto_loop_read(mosq, 1);
      if (rc == MOSQ_ERR_SUCCESS && s.have_socket && mosquitto_want_write(mosq)) rc = mosquitto_loop_write(mosq, 1);
      if (rc == MOSQ_ERR_SUCCESS && s.have_socket) rc = mosquitto_loop_misc(mosq);
      if (rc != MOSQ_ERR_SUCCESS || mosquitto_socket(mosq) < 0) {
        if (s.have_socket) {  // lost without the disconnect callback (e.g. a failed TCP/TLS connect)
          if (rc == MOSQ_ERR_TLS) s.SetError("TLS handshake with the broker failed");
          else if (rc == MOSQ_ERR_ERRNO) s.SetError(std::string("connection failed: ") + std::strerror(errno));
          s.have_socket = false;
          s.connected = false;
          s.outstanding = 0;
          if (s.state.load() != MqttState::kRefused) s.state = MqttState::kDisconnected;
          if (s.connects_failed != nullptr) s.connects_failed->Increment();
          if (mosquitto_socket(mosq) >= 0) mosquitto_disconnect(mosq);
          s.ScheduleRetry();
        }
      }
    }
  }
  // Clean stop: say offline (retained), give it up to 500 ms to leave, disconnect (no will then).
  if (s.connected) {
    if (mosquitto_publish(mosq, nullptr, s.status_topic.c_str(), static_cast<int>(offline.size()), offline.data(), 1,
                          true) == MOSQ_ERR_SUCCESS) {
      s.outstanding.fetch_add(1);
    }
    const auto deadline = SteadyClock::now() + std::chrono::milliseconds(500);
    while (s.connected && s.outstanding.load() > 0 && SteadyClock::now() < deadline) {
      if (mosquitto_loop(mosq, 20, 1) != MOSQ_ERR_SUCCESS) break;
    }
    mosquitto_disconnect(mosq);
    mosquitto_loop(mosq, 20, 1);
  }
  mosquitto_destroy(mosq);
}

}  // namespace uwb
