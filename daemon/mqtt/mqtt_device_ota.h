// The "ota" object of <prefix>/devices/<id>/status (docs/mqtt.md) and how often it is published:
// every OTA state change, download progress at most once a second per board (issues 14, 16).
// DeviceOtaJson is pure and thread-safe; MqttOtaThrottle is not thread-safe (the MQTT thread's).
#pragma once

#include <cstdint>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/ota/device_ota_table.h"

namespace uwb {

// Progress-only changes of a board's OTA status are published at most this often.
inline constexpr int64_t kMqttOtaProgressPeriodMs = 1000;

// {"state":"downloading","image_id","image_version","bytes_received","image_size_bytes","error",
//  "error_detail","running_version","updated_ms"}: the field names of uwb.v1.api.DeviceOta's JSON,
// state as OtaStateShortName, error as OtaErrorShortName ("" for none), updated_ms a number.
nlohmann::json DeviceOtaJson(const DeviceOtaStatus& s);

// Whether `a` and `b` differ at most in bytes_received and updated_ms (download progress).
bool MqttOtaProgressOnly(const DeviceOtaStatus& a, const DeviceOtaStatus& b);

// Whether `latest` must be published now when `published` went out at `published_at_ms` (null:
// nothing published yet): yes for anything but a change of bytes_received / updated_ms alone (a
// state, image, error or version change); a progress-only change once kMqttOtaProgressPeriodMs has
// passed since the last publication; never when nothing changed. Times in ms of one clock.
bool MqttOtaPublishDue(const DeviceOtaStatus* published, int64_t published_at_ms, const DeviceOtaStatus& latest,
                       int64_t now_ms);

// Per board: the latest OTA status offered and the one last published. Which status a device
// status message carries (Choose), what was sent (Published), and the boards whose held-back
// progress is due now (Due), so the last progress still goes out once its period has passed.
class MqttOtaThrottle {
 public:
  // The board's newest status (from the gateway's table).
  void Offer(uint64_t device_id, const DeviceOtaStatus& s);
  // The status to put in the board's message at `now_ms`: the latest if due, else the one
  // published before (held back); null when the board has none.
  const DeviceOtaStatus* Choose(uint64_t device_id, int64_t now_ms) const;
  // The board's message with `sent` (Choose's result) was published at `now_ms`.
  void Published(uint64_t device_id, const DeviceOtaStatus* sent, int64_t now_ms);
  // Boards whose latest status is held back and due at `now_ms`.
  std::vector<uint64_t> Due(int64_t now_ms) const;
  const DeviceOtaStatus* latest(uint64_t device_id) const;
  // Forget what was published (after a reconnect everything is published again).
  void ClearPublished();

 private:
  struct Sent {
    DeviceOtaStatus status;
    int64_t at_ms = 0;
  };
  std::unordered_map<uint64_t, DeviceOtaStatus> latest_;
  std::unordered_map<uint64_t, Sent> published_;
  std::unordered_set<uint64_t> held_;  // latest differs from published
};

}  // namespace uwb
