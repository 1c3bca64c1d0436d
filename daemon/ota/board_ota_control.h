// The rollout engine's view of the world (issue 14): how it commands boards, which boards exist, and
// what an image is. The daemon implements these; tests fake them.
//
//   BoardOtaControl  sends to one board: OtaOffer for an image (the chunk server streams it),
//                    Command OTA_APPLY (reboot into the verified image after delay_ms, on trial) or
//                    Command OTA_ABORT (drop the download, or roll a trial image back). Fire and forget:
//                    the outcome comes back as OtaStatus through RolloutEngine::OnOtaStatus. A board
//                    that is offline may drop the command; the engine offers again when it comes back.
//   FleetBoard       one approved board as the registry / store knows it when a rollout starts.
//   ImageInfo        one image of the firmware repository.
// Thread-safety: the engine calls these from its own thread (the caller of its methods), never
// concurrently; implementations must not call back into the engine.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace uwb {

class BoardOtaControl {
 public:
  virtual ~BoardOtaControl() = default;
  virtual void Offer(uint64_t device_id, uint32_t image_id) = 0;
  virtual void Apply(uint64_t device_id, uint32_t delay_ms) = 0;
  virtual void Abort(uint64_t device_id) = 0;
};

struct FleetBoard {
  uint64_t device_id = 0;
  std::string role;               // "tag", "anchor" or "" (none assigned)
  std::string hardware_revision;  // the board's Hello
  std::string firmware_version;   // the version it runs, "MAJOR.MINOR.PATCH"
  int64_t site_id = 0;            // an anchor's site (survey), 0: none
  int64_t last_seen_ms = 0;       // when the gateway last heard it (Unix ms), 0: never
};

struct ImageInfo {
  uint32_t image_id = 0;
  std::string version;            // "MAJOR.MINOR.PATCH"
  std::string hardware_revision;  // the boards it is built for; "" any
};

}  // namespace uwb
