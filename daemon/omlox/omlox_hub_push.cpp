#include "daemon/omlox/omlox_hub_push.h"

#include <pthread.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>

#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/omlox/omlox_location.h"

namespace uwb {

namespace {

int64_t UnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

constexpr std::chrono::milliseconds kBackoffMin{500};
constexpr std::chrono::milliseconds kBackoffMax{30000};
constexpr const char* kPath = "/v2/providers/locations";

}  // namespace

OmloxHubPush::OmloxHubPush(OmloxHubPushOptions options, PositionHub* hub, MetricsRegistry* metrics)
    : options_(std::move(options)), hub_(hub) {
  if (metrics == nullptr) return;
  auto& requests = metrics->AddCounterFamily("uwbd_omlox_hub_requests_total",
                                             "PUT /v2/providers/locations requests to the external omlox hub by result "
                                             "(ok: 2xx; error: no connection, timeout or another status).",
                                             {"result"});
  m_ok_ = &requests.WithLabels({"ok"});
  m_error_ = &requests.WithLabels({"error"});
  m_locations_ = &metrics->AddCounter("uwbd_omlox_hub_locations_total",
                                      "Locations the external omlox hub accepted (2xx).");
  m_superseded_ = &metrics->AddCounter("uwbd_omlox_hub_superseded_total",
                                       "Locations replaced by a newer one of the same tag before they could be pushed.");
  m_up_ = &metrics->AddGauge("uwbd_omlox_hub_up", "1 after an accepted push to the omlox hub, 0 after a failed one.");
}

OmloxHubPush::~OmloxHubPush() { Stop(); }

Status OmloxHubPush::Start() {
  Result<OmloxHubUrl> url = ParseOmloxHubUrl(options_.url);
  if (!url.ok()) return Status(StatusCode::kInvalidArgument, std::string("omlox_hub_url: ") + url.status().message());
  url_ = std::move(url).value();
  if (options_.max_batch == 0) options_.max_batch = 1;
  SubscriptionOptions so;
  so.capacity = std::max<size_t>(options_.queue, 16);
  so.name = "omlox-hub";  // drained every interval; no on_ready wake-ups
  sub_ = hub_->Subscribe(std::move(so));
  thread_ = std::thread([this] { Run(); });
  return Status::Ok();
}

void OmloxHubPush::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
  if (sub_) {
    hub_->Unsubscribe(sub_);
    sub_.reset();
  }
}

std::string OmloxHubPush::HealthJson() const {
  std::lock_guard<std::mutex> lock(health_mu_);
  nlohmann::json j = {{"state", state_}, {"url", options_.url}};
  if (!last_error_.empty()) j["last_error"] = last_error_;
  if (last_ok_ms_ != 0) j["last_ok_ms"] = last_ok_ms_;
  return j.dump();
}

void OmloxHubPush::Run() {
  pthread_setname_np(pthread_self(), "uwbd-omlox-hub");
  OmloxHubClient client({url_, options_.token, options_.ca_file, options_.timeout});
  std::map<uint64_t, nlohmann::json> pending;  // tag -> latest Location not yet accepted by the hub
  auto next_push = std::chrono::steady_clock::now();
  std::chrono::milliseconds backoff{0};
  std::string logged_error;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_until(lock, next_push, [&] { return stop_; });
      if (stop_) return;
    }
    PositionUpdate u;
    while (sub_->TryPop(&u)) {
      if (!HasOmloxLocation(u)) continue;
      auto [it, fresh] = pending.try_emplace(u.tag_device_id);
      if (!fresh && m_superseded_) m_superseded_->Increment();
      it->second = OmloxLocation(u, options_.zone_id);
    }
    if (pending.empty()) {
      next_push = std::chrono::steady_clock::now() + options_.interval;
      continue;
    }
    // Batches in tag order; a failed request keeps its locations (and every later one) pending.
    Status failed = Status::Ok();
    while (!pending.empty()) {
      nlohmann::json batch = nlohmann::json::array();
      auto end = pending.begin();
      for (size_t n = 0; end != pending.end() && n < options_.max_batch; ++end, ++n) batch.push_back(end->second);
      const Status st = client.Put(kPath, batch.dump());
      if (!st.ok()) {
        failed = st;
        break;
      }
      locations_sent_ += batch.size();
      ++requests_ok_;
      if (m_ok_) m_ok_->Increment();
      if (m_locations_) m_locations_->Increment(batch.size());
      pending.erase(pending.begin(), end);
    }
    const auto now = std::chrono::steady_clock::now();
    if (failed.ok()) {
      if (!logged_error.empty()) spdlog::info("omlox hub: {} accepts locations again", options_.url);
      logged_error.clear();
      backoff = std::chrono::milliseconds{0};
      next_push = now + options_.interval;
      std::lock_guard<std::mutex> lock(health_mu_);
      state_ = "ok";
      last_ok_ms_ = UnixMs();
      if (m_up_) m_up_->Set(1);
      continue;
    }
    ++requests_failed_;
    if (m_error_) m_error_->Increment();
    backoff = std::clamp(backoff * 2, kBackoffMin, kBackoffMax);
    next_push = now + std::max(backoff, options_.interval);
    if (failed.message() != logged_error) {  // once per distinct error, not per retry
      spdlog::warn("omlox hub: push failed: {} (retrying with backoff, locations coalesce per tag)", failed.message());
      logged_error = failed.message();
    }
    std::lock_guard<std::mutex> lock(health_mu_);
    state_ = "failing";
    last_error_ = failed.message();
    if (m_up_) m_up_->Set(0);
  }
}

}  // namespace uwb
