// OmloxHubPush: pushes tag locations to an external omlox hub (issue 16, "push to an external omlox
// hub when one is configured"; docs/omlox.md "Pushing to an omlox hub"): every `interval` the
// latest Location of each tag that moved on (omlox_location.h, the same objects as GET
// /v2/providers/locations) goes in one `PUT <url>/v2/providers/locations` with a JSON array (at most
// `max_batch` per request; more are split).
//
// Never on the ingest path: one hub subscriber with its own bounded ring (`queue` updates; the hub
// overwrites the oldest when it is full, counted in uwbd_hub_dropped_total) drained by a thread of
// its own that does every HTTP call (OmloxHubClient, blocking, with timeouts). While the hub is
// down or refusing, locations keep coalescing per tag (memory: one Location per tag), so the first
// push after it is back carries every tag's latest location; superseded ones are counted, not
// queued. Retries back off from 0.5 s to 30 s, reset by a 2xx answer.
// Metrics: uwbd_omlox_hub_requests_total{result="ok|error"}, uwbd_omlox_hub_locations_total (sent
// in accepted requests), uwbd_omlox_hub_superseded_total (replaced by a newer location before they
// could be sent), uwbd_omlox_hub_up (1 after an accepted request, 0 after a failed one).
//
// Ownership: the hub and the metrics registry must outlive the pusher.
// Thread-safety: Start/Stop from one thread; HealthJson() and the counters from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "core/common/status.h"
#include "daemon/omlox/omlox_hub_client.h"

namespace uwb {

class Counter;
class Gauge;
class MetricsRegistry;
class PositionHub;
class Subscription;

struct OmloxHubPushOptions {
  std::string url;                                // http(s)://host[:port][/base]
  std::string token;                              // bearer token; "" = none
  std::string ca_file;                            // https: PEM CA bundle; "" = system default
  std::string zone_id;                            // Location.source (uwbd's site_id)
  std::chrono::milliseconds interval{200};        // one push per interval at most
  std::chrono::milliseconds timeout{2000};        // per HTTP connect / request
  size_t max_batch = 500;                         // Locations per request
  size_t queue = 4096;                            // hub ring, updates
};

class OmloxHubPush {
 public:
  // `metrics` may be null. Registers uwbd_omlox_hub_* in it.
  OmloxHubPush(OmloxHubPushOptions options, PositionHub* hub, MetricsRegistry* metrics);
  ~OmloxHubPush();
  OmloxHubPush(const OmloxHubPush&) = delete;
  OmloxHubPush& operator=(const OmloxHubPush&) = delete;

  // Checks the URL (kInvalidArgument naming the problem), subscribes and starts the thread. Does not
  // wait for the hub.
  Status Start();
  // Stops the thread (an HTTP call in flight ends within `timeout`). Idempotent.
  void Stop();

  // {"state":"ok"|"failing"|"waiting","url":...,"last_error":...,"last_ok_ms":...} for /healthz:
  // "waiting" until the first push was tried.
  std::string HealthJson() const;
  uint64_t locations_sent() const { return locations_sent_.load(); }
  uint64_t requests_failed() const { return requests_failed_.load(); }
  uint64_t requests_ok() const { return requests_ok_.load(); }

 private:
  void Run();

  OmloxHubPushOptions options_;
  OmloxHubUrl url_;
  PositionHub* hub_;
  std::shared_ptr<Subscription> sub_;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;  // guarded by mu_

  mutable std::mutex health_mu_;
  std::string state_ = "waiting", last_error_;  // guarded by health_mu_
  int64_t last_ok_ms_ = 0;                      // guarded by health_mu_

  std::atomic<uint64_t> locations_sent_{0}, requests_failed_{0}, requests_ok_{0};
  Counter* m_ok_ = nullptr;
  Counter* m_error_ = nullptr;
  Counter* m_locations_ = nullptr;
  Counter* m_superseded_ = nullptr;
  Gauge* m_up_ = nullptr;
};

}  // namespace uwb
