// MqttPublisher: publishes the position hub's updates to an MQTT broker over libmosquitto
// (topics and payloads in daemon/mqtt/mqtt_payload.h and docs/mqtt.md).
//
// Never on the ingest path: the publisher is one hub subscriber with its own bounded ring
// (MqttOptions::queue updates; when it is full the hub overwrites the oldest, counted as
// uwbd_mqtt_dropped_total{reason="queue_full"}). One thread of its own does all MQTT work with
// libmosquitto's non-blocking calls (connect, TLS handshake, reads, writes) and poll(); nothing the
// broker does (down, slow, refusing the login) reaches the hub's Publish(). Messages that cannot be
// handed to the broker are dropped and counted by reason: "disconnected" (no session), "broker_slow"
// (kMaxOutstanding messages not yet written/acknowledged), "error" (libmosquitto refused the publish).
// Latency: the thread sleeps in poll() and is woken by the hub when its ring goes from empty to
// non-empty (and by OfferDevices/OfferDeviceOta/Stop); when several updates wait it writes them as one
// batch (TCP_CORK, one flush), a lone one at once (TCP_NODELAY). It runs at uwbd's nice +
// MqttOptions::thread_nice (a small CPU share when the cores are short) with a short EEVDF slice
// (kThreadSliceNs: picked soon after a wake-up). docs/mqtt.md "Latency".
// Reconnect: exponential backoff from 0.5 s to 30 s, reset by an accepted CONNACK.
// Events: the hub's events (firmware rollouts, calibration runs; PositionHub::SubscribeEvents) go to
// <prefix>/events as {"site","type":<topic>,"time",...the event's fields} (native layout only);
// picked up within the thread's poll period (at most 1 s).
// Retained: <prefix>/tags/<id>/position and <prefix>/gateway/status ("online" after each connect,
// "offline" as the last will and at a clean Stop()).
//
// Ownership: the hub and the metrics registry must outlive the publisher; metrics callbacks hold
// only shared state, so a scrape after destruction is safe.
// Thread-safety: Start/Stop from one thread; Health() and the counters from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "core/common/status.h"
#include "daemon/mqtt/mqtt_options.h"
#include "daemon/ota/device_ota_table.h"
#include "daemon/store/store_types.h"

namespace uwb {

class Counter;
class MetricsRegistry;
class PositionHub;
class Subscription;
class EventSubscription;
struct PositionUpdate;

enum class MqttState : uint8_t {
  kStopped = 0,
  kConnecting,    // TCP/TLS connect or CONNECT sent, no CONNACK yet
  kConnected,     // CONNACK accepted
  kDisconnected,  // lost or never reached; retrying with backoff
  kRefused,       // the broker refused the CONNECT (login, client id); retrying with backoff
};
const char* MqttStateName(MqttState s);  // "stopped", "connecting", "connected", "disconnected", "refused"

class MqttPublisher {
 public:
  // Messages written/unacknowledged at once before further ones are dropped as broker_slow.
  static constexpr uint64_t kMaxOutstanding = 1000;
  // The EEVDF time slice the publisher thread asks for (ns; Linux >= 6.12, the shortest allowed).
  static constexpr uint64_t kThreadSliceNs = 100'000;

  // `metrics` may be null (no metrics). Registers uwbd_mqtt_* in it.
  MqttPublisher(MqttOptions options, PositionHub* hub, MetricsRegistry* metrics);
  ~MqttPublisher();
  MqttPublisher(const MqttPublisher&) = delete;
  MqttPublisher& operator=(const MqttPublisher&) = delete;

  // Creates the client (kInvalidArgument if libmosquitto rejects the TLS files or the client id),
  // subscribes to the hub and starts the thread. Does not wait for the broker.
  Status Start();
  // Publishes "offline" to the gateway status (waits at most 500 ms for it to go out), disconnects
  // and joins the thread. Idempotent.
  void Stop();

  // A snapshot of every device record (e.g. from Store::ListDevices), `now_ms` Unix ms. The MQTT
  // thread publishes <prefix>/devices/<id>/status (retained) for each device whose status changed
  // (and all of them after each connect) and device events (approval, config ack) between
  // snapshots. Native layout only. Never blocks: a newer snapshot replaces one not yet handled.
  // `ota`: the boards' latest OTA statuses at the time of the snapshot (DeviceOtaTable::all()); a
  // board's status carries its "ota" object (docs/mqtt.md).
  void OfferDevices(std::vector<DeviceRecord> devices, int64_t now_ms,
                    std::unordered_map<uint64_t, DeviceOtaStatus> ota = {});
  // A board's new OTA status (the DeviceOtaTable listener, on the store thread). The MQTT thread
  // republishes the board's status for every OTA state change, in order, and for progress at most
  // once a second (kMqttOtaProgressPeriodMs; the last progress goes out once the second has passed).
  // Consecutive progress-only statuses not yet handled are merged. Never blocks for long (a mutex).
  // The board's record comes from the snapshots (OfferDevices); for a board no snapshot had yet
  // (KnowsDevice false) pass `record` (e.g. Store::GetDevice), else the status waits for the next
  // snapshot. Native layout only.
  void OfferDeviceOta(uint64_t device_id, const DeviceOtaStatus& status,
                      std::optional<DeviceRecord> record = std::nullopt);
  // Whether a snapshot or an OfferDeviceOta record had board `device_id`. Any thread.
  bool KnowsDevice(uint64_t device_id) const;

  MqttState state() const;
  // {"state":"connected","broker":"mqtt://...","last_error":"..."} for /healthz.
  std::string HealthJson() const;
  uint64_t published() const;                // messages written to the broker (QoS 0) or acknowledged
  uint64_t dropped() const;                  // all drop reasons together
  // The publisher thread's scheduler slice as the kernel reported it back once the thread set it
  // (kThreadSliceNs), in ns; 0 before that or where the kernel has no custom slices (< 6.12).
  uint64_t thread_slice_ns() const;
  const MqttOptions& options() const { return options_; }

  // Measurement seam (bench/gateway_bench.cpp's per-leg latency): called on the MQTT thread for each
  // position update handed to libmosquitto (<prefix>/tags/<id>/position or the PANS location), with
  // CLOCK_REALTIME ns of when the thread took it from the hub ring and when mosquitto_publish
  // returned (QoS 0 without a backlog: written to the socket). Set before Start(); empty = none.
  using PublishTrace = std::function<void(const PositionUpdate& u, int64_t popped_ns, int64_t handed_ns)>;
  void SetPublishTrace(PublishTrace trace) { trace_ = std::move(trace); }

  struct Shared;  // state shared with the metrics callbacks and the libmosquitto callbacks

 private:
  void Run();

  MqttOptions options_;
  PositionHub* hub_;
  std::shared_ptr<Shared> shared_;
  std::shared_ptr<Subscription> sub_;
  std::shared_ptr<EventSubscription> events_;  // the hub's events (rollouts, calibration runs)
  std::thread thread_;
  int wake_fd_ = -1;
  PublishTrace trace_;
};

}  // namespace uwb
