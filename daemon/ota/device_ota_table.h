// DeviceOtaTable (issues 14 and 16): each board's latest OtaStatus, as the Devices API
// (uwb.v1.api.Device.ota), uwbctl and the MQTT device status show it.
//
// In memory only: what the boards reported since uwbd started (nothing is stored; after a restart a
// board is unknown here until it reports again; boards re-send their status after boot when it is
// not IDLE). An entry is replaced by every OtaStatus the board sends and never removed.
// Fed by the gateway (daemon/ingest/gateway.h) with every OtaStatus of an approved board, next to
// the rollout engine. The image size is the caller's (the firmware repository's size of image_id,
// 0 when unknown); the time is the gateway's wall clock when the status arrived.
// Thread-safety: none, as RolloutEngine: every call on one thread (uwbd: the store thread); the
// listener is called on that thread, inside Apply.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <unordered_map>

#include "uwb/v1/device.pb.h"

namespace uwb {

struct DeviceOtaStatus {
  v1::OtaState state = v1::OTA_STATE_UNSPECIFIED;
  uint32_t image_id = 0;            // 0: none
  std::string image_version;        // "MAJOR.MINOR.PATCH" of the offered / trial image
  uint32_t bytes_received = 0;      // contiguous bytes of the image file the board holds
  uint32_t image_size_bytes = 0;    // whole image file (header + payload); 0 = unknown image
  v1::OtaError error = v1::OTA_ERROR_NONE;
  std::string error_detail;
  std::string running_version;      // the version the board executes now
  int64_t updated_ms = 0;           // Unix ms, gateway wall time of the last OtaStatus

  bool operator==(const DeviceOtaStatus&) const = default;
};

// "idle", "downloading", "verifying", "ready", "applied", "failed", "trial", "rolled_back";
// "unspecified" for UNSPECIFIED and unknown values.
const char* OtaStateShortName(v1::OtaState s);
// The OtaError name without "OTA_ERROR_" ("HASH_MISMATCH"); "" for NONE; the number for a value
// this build does not know.
std::string OtaErrorShortName(v1::OtaError e);
// Percent of the image held, 0..100 (rounded down); -1 when the image size is unknown.
int OtaProgressPercent(const DeviceOtaStatus& s);

class DeviceOtaTable {
 public:
  // Called after every Apply with the board's new entry.
  using Listener = std::function<void(uint64_t device_id, const DeviceOtaStatus& status)>;

  // Records `status` as board `device_id`'s latest. Returns the new entry.
  const DeviceOtaStatus& Apply(uint64_t device_id, const v1::OtaStatus& status, uint32_t image_size_bytes,
                               int64_t wall_ms);
  // Null when the board sent no OtaStatus since start. The pointer is valid until the next Apply.
  const DeviceOtaStatus* Find(uint64_t device_id) const;
  const std::unordered_map<uint64_t, DeviceOtaStatus>& all() const { return entries_; }
  // One listener; an empty function removes it.
  void set_listener(Listener listener) { listener_ = std::move(listener); }

 private:
  std::unordered_map<uint64_t, DeviceOtaStatus> entries_;
  Listener listener_;
};

}  // namespace uwb
