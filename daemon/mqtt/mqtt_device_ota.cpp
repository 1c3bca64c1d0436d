// The device status "ota" object and its publication throttle (see mqtt_device_ota.h).
#include "daemon/mqtt/mqtt_device_ota.h"

namespace uwb {

nlohmann::json DeviceOtaJson(const DeviceOtaStatus& s) {
  return nlohmann::json{{"state", OtaStateShortName(s.state)},
                        {"image_id", s.image_id},
                        {"image_version", s.image_version},
                        {"bytes_received", s.bytes_received},
                        {"image_size_bytes", s.image_size_bytes},
                        {"error", OtaErrorShortName(s.error)},
                        {"error_detail", s.error_detail},
                        {"running_version", s.running_version},
                        {"updated_ms", s.updated_ms}};
}

bool MqttOtaProgressOnly(const DeviceOtaStatus& a, const DeviceOtaStatus& b) {
  return a.state == b.state && a.image_id == b.image_id && a.image_version == b.image_version &&
         a.image_size_bytes == b.image_size_bytes && a.error == b.error && a.error_detail == b.error_detail &&
         a.running_version == b.running_version;
}

bool MqttOtaPublishDue(const DeviceOtaStatus* published, int64_t published_at_ms, const DeviceOtaStatus& latest,
                       int64_t now_ms) {
  if (published == nullptr) return true;
  if (*published == latest) return false;
  if (!MqttOtaProgressOnly(*published, latest)) return true;
  if (published->bytes_received == latest.bytes_received) return false;  // only the time moved
  return now_ms - published_at_ms >= kMqttOtaProgressPeriodMs;
}

void MqttOtaThrottle::Offer(uint64_t device_id, const DeviceOtaStatus& s) {
  latest_[device_id] = s;
  const auto p = published_.find(device_id);
  if (p == published_.end() || !(p->second.status == s)) {
    held_.insert(device_id);
  } else {
    held_.erase(device_id);
  }
}

const DeviceOtaStatus* MqttOtaThrottle::Choose(uint64_t device_id, int64_t now_ms) const {
  const auto l = latest_.find(device_id);
  if (l == latest_.end()) return nullptr;
  const auto p = published_.find(device_id);
  if (p == published_.end()) return &l->second;
  return MqttOtaPublishDue(&p->second.status, p->second.at_ms, l->second, now_ms) ? &l->second : &p->second.status;
}

void MqttOtaThrottle::Published(uint64_t device_id, const DeviceOtaStatus* sent, int64_t now_ms) {
  if (sent == nullptr) return;
  auto p = published_.find(device_id);
  if (p == published_.end() || !(p->second.status == *sent)) {
    const DeviceOtaStatus copy = *sent;  // `sent` may point into published_
    published_[device_id] = Sent{copy, now_ms};
  }
  const auto l = latest_.find(device_id);
  if (l != latest_.end() && l->second == published_[device_id].status) held_.erase(device_id);
}

std::vector<uint64_t> MqttOtaThrottle::Due(int64_t now_ms) const {
  std::vector<uint64_t> out;
  for (uint64_t id : held_) {
    const auto p = published_.find(id);
    const auto l = latest_.find(id);
    if (l == latest_.end()) continue;
    if (MqttOtaPublishDue(p == published_.end() ? nullptr : &p->second.status,
                          p == published_.end() ? 0 : p->second.at_ms, l->second, now_ms)) {
      out.push_back(id);
    }
  }
  return out;
}

const DeviceOtaStatus* MqttOtaThrottle::latest(uint64_t device_id) const {
  const auto l = latest_.find(device_id);
  return l == latest_.end() ? nullptr : &l->second;
}

void MqttOtaThrottle::ClearPublished() {
  published_.clear();
  held_.clear();
  for (const auto& [id, s] : latest_) held_.insert(id);
}

}  // namespace uwb
