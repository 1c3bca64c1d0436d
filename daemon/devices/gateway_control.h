// GatewayControl: the operator's handle on the running gateway; the public API (daemon/api) maps
// its RPCs onto it.
//
// Every call is safe from any thread: it posts the work to the gateway thread and returns a future
// that is ready once the work is done — for store changes, once they are durable (committed with
// synchronous=FULL), so an acknowledged change survives kill -9. Changes that affect boards (survey,
// approvals, site settings) make a new config revision, whose number is in ControlReply::revision;
// the gateway starts pushing it to every affected board at once.
// Errors: each future holds a Result<ControlReply>: the reply when OK, else a Status with an owned
// message naming what was refused (store errors pass through with their code and message).
// If the gateway is not running the future is never satisfied; wait with a timeout.
#pragma once

#include <cstdint>
#include <functional>
#include <future>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "daemon/store/store_types.h"

namespace uwb {

class Store;
class CalibrationRun;
struct CalibrationOptions;
class TagCalibration;
struct TagCalibrationRequest;

// What a successful GatewayControl call answers.
struct ControlReply {
  int64_t revision = 0;     // latest config revision after the call (0: none yet)
  uint32_t command_id = 0;  // SendCommand: the id the board echoes in its CommandAck
  uint32_t calibration_run = 0;  // StartCalibration: the run's id
  uint32_t tag_calibration = 0;  // StartTagCalibration: the calibration's id
  uint32_t settings_sequence = 0;  // AcceptTagCalibration: the BoardSettings sequence sent
};

// Add-or-update of one surveyed anchor; unset members keep their value (update) or take the
// defaults of AnchorFields (add; x, y, z are then required).
struct AnchorEdit {
  std::string id;
  std::optional<double> x_m, y_m, z_m;
  std::optional<uint16_t> antenna_delay_ticks;
  std::optional<std::optional<uint64_t>> device_id;  // engaged-but-empty: no board
  std::string who = "api";
};

// Board commands the operator may send (proto/uwb/v1/device.proto CommandType).
enum class BoardCommand : uint8_t {
  kIdentify,  // blink LED 0 for duration_ms (0: the board's default, 5 s)
  kReboot,    // reboot after duration_ms
  kOtaApply,  // reboot into the verified (READY) OTA image after duration_ms, on trial (issue 14)
  kOtaAbort,  // drop the OTA download, or roll a TRIAL image back now (issue 14)
};

class GatewayControl {
 public:
  virtual ~GatewayControl() = default;
  // Approves a pending (or rejected) device: assigns the lowest free UWB short address and `role`
  // (default: the role its Hello asked for, else tag), derives its session keys, sends Welcome and
  // its config.
  virtual std::future<Result<ControlReply>> ApproveDevice(uint64_t device_id, std::optional<DeviceRole> role) = 0;
  // Rejects a device (also an approved one: its session is dropped, its address freed).
  virtual std::future<Result<ControlReply>> RejectDevice(uint64_t device_id) = 0;
  // Every change of the survey (add, update, delete, import) goes through here: `change` runs on the
  // store in order with the other changes; if it succeeds the gateway reloads the survey, makes a
  // new revision if the boards' config changed, and pushes it. `change` owns what it captures; what
  // it must report back it writes into state the caller shares with it (e.g. a shared_ptr), read
  // once the future is ready. Its failure is the future's result.
  virtual std::future<Result<ControlReply>> ChangeSurvey(std::function<Status(Store&)> change) = 0;
  // Shorthands for ChangeSurvey: add-or-update of one anchor (who = edit.who), delete (who = "api").
  virtual std::future<Result<ControlReply>> UpsertAnchor(const AnchorEdit& edit) = 0;
  virtual std::future<Result<ControlReply>> DeleteAnchor(const std::string& anchor_id) = 0;
  // Schedule / PHY / filter settings as JSON (daemon/configpush/site_config.h); absent members keep
  // their value.
  virtual std::future<Result<ControlReply>> SetSiteSettings(const std::string& json) = 0;
  // Sends one sealed Command downlink to an approved board at the address it last sent from. The
  // future is ready once the datagram went out (UDP: not retransmitted, the board may not get it;
  // its CommandAck is counted in uwbd_command_acks_total{result}); ControlReply::command_id is the
  // command's id. Errors: kNotFound (unknown device), kFailedPrecondition (not approved, or no
  // session yet: not heard from since approval or since uwbd started), kUnavailable (send failed).
  virtual std::future<Result<ControlReply>> SendCommand(uint64_t device_id, BoardCommand command,
                                                 uint32_t duration_ms) = 0;
  // Calibration runs (issue 13; daemon/core/calibration_run.h, GatewayCore::StartCalibration /
  // AcceptCalibration): start one (ControlReply::calibration_run is its id), accept its result
  // (`anchor_ids` empty: every acceptable anchor; `who` recorded in the survey history), and read
  // the latest run: `read` runs on the gateway thread with the run (null: none) and copies what it
  // needs; the future is ready after it ran.
  virtual std::future<Result<ControlReply>> StartCalibration(const CalibrationOptions& options) = 0;
  virtual std::future<Result<ControlReply>> AcceptCalibration(uint32_t run_id, std::vector<std::string> anchor_ids,
                                                              std::string who) = 0;
  virtual std::future<Result<ControlReply>> ReadCalibration(std::function<void(const CalibrationRun*, int64_t now_ns)> read) = 0;
  // Tag calibration at a surveyed point (issue 13; daemon/core/tag_calibration.h,
  // GatewayCore::StartTagCalibration / AcceptTagCalibration): start (ControlReply::tag_calibration is
  // its id), accept (`force`: also a result flagged inconsistent; ControlReply::settings_sequence is
  // the BoardSettings sent), and read the latest one with the tag's record (null: none).
  virtual std::future<Result<ControlReply>> StartTagCalibration(const TagCalibrationRequest& request) = 0;
  virtual std::future<Result<ControlReply>> AcceptTagCalibration(uint32_t id, bool force, std::string who) = 0;
  virtual std::future<Result<ControlReply>> ReadTagCalibration(
      std::function<void(const TagCalibration*, const DeviceRecord* tag, int64_t now_ns)> read) = 0;
};

}  // namespace uwb
