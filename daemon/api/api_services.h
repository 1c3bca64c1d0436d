// The uwb.v1.api gRPC services of uwbd (proto/uwb/v1/*.proto). One implementation serves both
// transports: gRPC directly, REST/JSON and WebSocket through rest_gateway.h over an in-process channel.
//
// Every call first checks the bearer token in the "authorization" metadata (UNAUTHENTICATED when
// missing or unknown, PERMISSION_DENIED when the role is too low): reads need viewer, survey /
// device / config changes operator, tokens admin. Errors carry real status codes: INVALID_ARGUMENT
// naming the field, NOT_FOUND, ALREADY_EXISTS, FAILED_PRECONDITION (e.g. a stale expected_version),
// UNAVAILABLE when the store thread does not answer within ApiDeps::timeout.
// Board-affecting changes go through GatewayControl when the gateway core runs: approve/reject,
// site settings and anchor deletes call it directly; anchor create/update/import are written to
// the store (keeping the caller's identity and expected_version) and then an empty UpsertAnchor
// makes the gateway reload the survey, make a config revision and push it. Without a gateway
// (ApiDeps::gateway null) changes are written to the store only. Everything else uses the Store
// on its thread (StoreRunner).
// Ownership: the services borrow ApiDeps' pointees, which must outlive the gRPC server.
// Thread-safety: methods run concurrently on gRPC's threads; all shared state is behind the
// StoreRunner, the TokenRegistry and the hub.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <string>

#include "daemon/api/store_runner.h"
#include "daemon/api/token_auth.h"
#include "daemon/api/token_use.h"
#include "daemon/devices/gateway_control.h"
#include "daemon/firmware/firmware_repository.h"
#include "daemon/hub/position_hub.h"
#include "uwb/v1/anchors.grpc.pb.h"
#include "uwb/v1/calibration.grpc.pb.h"
#include "uwb/v1/config.grpc.pb.h"
#include "uwb/v1/devices.grpc.pb.h"
#include "uwb/v1/firmware.grpc.pb.h"
#include "uwb/v1/positions.grpc.pb.h"
#include "uwb/v1/rollouts.grpc.pb.h"
#include "uwb/v1/sites.grpc.pb.h"
#include "uwb/v1/tokens.grpc.pb.h"

namespace uwb {

class DeviceOtaTable;
class RolloutEngine;

struct ApiDeps {
  StoreRunner* store = nullptr;       // required
  GatewayControl* gateway = nullptr;  // optional, see above
  TokenRegistry* tokens = nullptr;    // required
  TokenUseRecorder* token_uses = nullptr;  // optional: Authorize() notes each verified token's use
  PositionHub* hub = nullptr;         // required by WatchPositions, WatchRolloutEvents
  // Optional (issue 14): the rollout engine, called on the store thread (it runs there; see
  // daemon/ota/rollout_engine.h). Null: the RolloutService answers UNAVAILABLE.
  RolloutEngine* rollouts = nullptr;
  FirmwareRepository* firmware = nullptr;  // FirmwareService; null: UNAVAILABLE (no gateway running)
  // Optional (issues 14, 16): each board's latest OtaStatus (Device.ota), read on the store thread
  // (where the gateway keeps it). Null: devices have no ota.
  const DeviceOtaTable* device_ota = nullptr;
  std::chrono::milliseconds timeout{5000};  // per store / gateway call
  size_t watch_queue = 256;           // hub ring per WatchPositions stream
};

// OK with *who = "token:<id>(<name>)" when the call's bearer token has at least `need`. A token that
// verifies counts as used (ApiDeps::token_uses), whatever the outcome of the role check.
grpc::Status Authorize(const ApiDeps& deps, const grpc::ServerContext* ctx, ApiRole need, std::string* who);
// The same check for an "authorization" value that did not come through gRPC (uwbd's own HTTP
// routes, e.g. the streamed firmware upload).
grpc::Status AuthorizeBearer(const ApiDeps& deps, std::string_view authorization, ApiRole need, std::string* who);

namespace api = ::uwb::v1::api;

class SitesServiceImpl final : public api::SitesService::Service {
 public:
  explicit SitesServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status ListSites(grpc::ServerContext*, const api::ListSitesRequest*, api::ListSitesResponse*) override;
  grpc::Status GetSite(grpc::ServerContext*, const api::GetSiteRequest*, api::Site*) override;
  grpc::Status CreateSite(grpc::ServerContext*, const api::CreateSiteRequest*, api::Site*) override;
  grpc::Status UpdateSite(grpc::ServerContext*, const api::UpdateSiteRequest*, api::Site*) override;
  grpc::Status DeleteSite(grpc::ServerContext*, const api::DeleteSiteRequest*, google::protobuf::Empty*) override;
  grpc::Status SetFloorPlan(grpc::ServerContext*, const api::FloorPlan*, api::Site*) override;
  grpc::Status GetFloorPlan(grpc::ServerContext*, const api::GetFloorPlanRequest*, api::FloorPlan*) override;

 private:
  ApiDeps d_;
};

class AnchorsServiceImpl final : public api::AnchorsService::Service {
 public:
  explicit AnchorsServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status ListAnchors(grpc::ServerContext*, const api::ListAnchorsRequest*, api::ListAnchorsResponse*) override;
  grpc::Status GetAnchor(grpc::ServerContext*, const api::GetAnchorRequest*, api::Anchor*) override;
  grpc::Status CreateAnchor(grpc::ServerContext*, const api::CreateAnchorRequest*, api::AnchorResponse*) override;
  grpc::Status UpdateAnchor(grpc::ServerContext*, const api::UpdateAnchorRequest*, api::AnchorResponse*) override;
  grpc::Status DeleteAnchor(grpc::ServerContext*, const api::DeleteAnchorRequest*, google::protobuf::Empty*) override;
  grpc::Status ImportAnchors(grpc::ServerContext*, const api::ImportAnchorsRequest*,
                             api::ImportAnchorsResponse*) override;
  grpc::Status ExportAnchors(grpc::ServerContext*, const api::ExportAnchorsRequest*,
                             api::ExportAnchorsResponse*) override;
  grpc::Status GetAnchorHistory(grpc::ServerContext*, const api::GetAnchorHistoryRequest*,
                                api::GetAnchorHistoryResponse*) override;

 private:
  ApiDeps d_;
};

class DevicesServiceImpl final : public api::DevicesService::Service {
 public:
  explicit DevicesServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status ListDevices(grpc::ServerContext*, const api::ListDevicesRequest*, api::ListDevicesResponse*) override;
  grpc::Status GetDevice(grpc::ServerContext*, const api::GetDeviceRequest*, api::Device*) override;
  grpc::Status ApproveDevice(grpc::ServerContext*, const api::ApproveDeviceRequest*, api::DeviceResponse*) override;
  grpc::Status RejectDevice(grpc::ServerContext*, const api::RejectDeviceRequest*, api::DeviceResponse*) override;
  grpc::Status SetDeviceRole(grpc::ServerContext*, const api::SetDeviceRoleRequest*, api::DeviceResponse*) override;
  grpc::Status IdentifyDevice(grpc::ServerContext*, const api::IdentifyDeviceRequest*, api::CommandResponse*) override;
  grpc::Status RebootDevice(grpc::ServerContext*, const api::RebootDeviceRequest*, api::CommandResponse*) override;

 private:
  grpc::Status Load(uint64_t id, api::Device* out);
  // Waits for a gateway change of device `id`, then answers with the device and the revision made.
  grpc::Status AfterGateway(uint64_t id, std::future<Result<ControlReply>> change, const std::string& what,
                            api::DeviceResponse* out);
  ApiDeps d_;
};

class PositionsServiceImpl final : public api::PositionsService::Service {
 public:
  explicit PositionsServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status GetLatestPositions(grpc::ServerContext*, const api::GetLatestPositionsRequest*,
                                  api::GetLatestPositionsResponse*) override;
  grpc::Status ListPositionHistory(grpc::ServerContext*, const api::ListPositionHistoryRequest*,
                                   api::ListPositionHistoryResponse*) override;
  // Runs until the client cancels or the server shuts down (Shutdown()).
  grpc::Status WatchPositions(grpc::ServerContext*, const api::WatchPositionsRequest*,
                              grpc::ServerWriter<api::PositionUpdate>*) override;
  // Ends every running WatchPositions (before grpc::Server::Shutdown, which waits for them).
  void Shutdown() { stopping_.store(true); }

 private:
  ApiDeps d_;
  std::atomic<bool> stopping_{false};
};

class ConfigServiceImpl final : public api::ConfigService::Service {
 public:
  explicit ConfigServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status GetSettings(grpc::ServerContext*, const api::GetSettingsRequest*, api::SettingsResponse*) override;
  grpc::Status UpdateSettings(grpc::ServerContext*, const api::UpdateSettingsRequest*,
                              api::SettingsResponse*) override;
  grpc::Status ListRevisions(grpc::ServerContext*, const api::ListRevisionsRequest*,
                             api::ListRevisionsResponse*) override;
  grpc::Status GetRevision(grpc::ServerContext*, const api::GetRevisionRequest*, api::ConfigRevision*) override;
  grpc::Status GetConfigStatus(grpc::ServerContext*, const api::GetConfigStatusRequest*,
                               api::GetConfigStatusResponse*) override;

 private:
  grpc::Status ReadSettings(api::SettingsResponse* out);
  ApiDeps d_;
};

// Calibration runs (issue 13): start needs operator, read viewer, accept operator. Without a gateway
// core: UNAVAILABLE. Errors of the core pass through (INVALID_ARGUMENT naming the anchor,
// FAILED_PRECONDITION while another run is going, NOT_FOUND for an unknown run). Tag calibration
// likewise (FAILED_PRECONDITION: too few anchors, still collecting, a flagged result without force).
class CalibrationServiceImpl final : public api::CalibrationService::Service {
 public:
  explicit CalibrationServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status StartCalibration(grpc::ServerContext*, const api::StartCalibrationRequest*, api::CalibrationRun*) override;
  grpc::Status GetCalibration(grpc::ServerContext*, const api::GetCalibrationRequest*, api::CalibrationRun*) override;
  grpc::Status ListCalibrationRuns(grpc::ServerContext*, const api::ListCalibrationRunsRequest*,
                                   api::ListCalibrationRunsResponse*) override;
  grpc::Status AcceptCalibration(grpc::ServerContext*, const api::AcceptCalibrationRequest*,
                                 api::AcceptCalibrationResponse*) override;
  // Tag calibration at a surveyed point: start and accept need operator, read viewer.
  grpc::Status CalibrateTag(grpc::ServerContext*, const api::CalibrateTagRequest*, api::TagCalibration*) override;
  grpc::Status GetTagCalibration(grpc::ServerContext*, const api::GetTagCalibrationRequest*, api::TagCalibration*) override;
  // Kept tag calibrations, newest first (the store's, the gateway's latest with its live state).
  grpc::Status ListTagCalibrations(grpc::ServerContext*, const api::ListTagCalibrationsRequest*,
                                   api::ListTagCalibrationsResponse*) override;
  grpc::Status AcceptTagCalibration(grpc::ServerContext*, const api::AcceptTagCalibrationRequest*,
                                    api::TagCalibration*) override;

 private:
  grpc::Status Read(uint32_t run_id, api::CalibrationRun* out);
  grpc::Status ReadTag(uint32_t id, api::TagCalibration* out);
  ApiDeps d_;
};

// Firmware rollouts (issue 14; daemon/ota/rollout_engine.h): reads need viewer, create / pause /
// resume / abort operator. The engine's errors pass through (INVALID_ARGUMENT naming the field,
// NOT_FOUND for an unknown image / board / rollout, FAILED_PRECONDITION for a state that does not
// allow the action or a board busy in another rollout). WatchRolloutEvents streams the hub's
// "rollout" events until the client cancels or Shutdown().
class RolloutServiceImpl final : public api::RolloutService::Service {
 public:
  explicit RolloutServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status CreateRollout(grpc::ServerContext*, const api::CreateRolloutRequest*, api::Rollout*) override;
  grpc::Status ListRollouts(grpc::ServerContext*, const api::ListRolloutsRequest*, api::ListRolloutsResponse*) override;
  grpc::Status GetRollout(grpc::ServerContext*, const api::GetRolloutRequest*, api::Rollout*) override;
  grpc::Status PauseRollout(grpc::ServerContext*, const api::RolloutActionRequest*, api::Rollout*) override;
  grpc::Status ResumeRollout(grpc::ServerContext*, const api::RolloutActionRequest*, api::Rollout*) override;
  grpc::Status AbortRollout(grpc::ServerContext*, const api::RolloutActionRequest*, api::Rollout*) override;
  grpc::Status ListRolloutEvents(grpc::ServerContext*, const api::ListRolloutEventsRequest*,
                                 api::ListRolloutEventsResponse*) override;
  grpc::Status WatchRolloutEvents(grpc::ServerContext*, const api::WatchRolloutEventsRequest*,
                                  grpc::ServerWriter<api::RolloutEvent>*) override;
  void Shutdown() { stopping_.store(true); }

 private:
  enum class Action { kPause, kResume, kAbort };
  grpc::Status Act(grpc::ServerContext* ctx, uint32_t id, Action action, api::Rollout* out);
  ApiDeps d_;
  std::atomic<bool> stopping_{false};
};

// The firmware repository (issue 14; daemon/firmware/firmware_repository.h): list and get need
// viewer, upload and delete operator. Upload refusals are INVALID_ARGUMENT naming the reason,
// RESOURCE_EXHAUSTED beyond the size limit; delete of an image a rollout uses FAILED_PRECONDITION.
class FirmwareServiceImpl final : public api::FirmwareService::Service {
 public:
  explicit FirmwareServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status ListFirmware(grpc::ServerContext*, const api::ListFirmwareRequest*, api::ListFirmwareResponse*) override;
  grpc::Status GetFirmware(grpc::ServerContext*, const api::GetFirmwareRequest*, api::FirmwareImage*) override;
  grpc::Status DeleteFirmware(grpc::ServerContext*, const api::DeleteFirmwareRequest*, google::protobuf::Empty*) override;
  grpc::Status UploadFirmware(grpc::ServerContext*, grpc::ServerReader<api::UploadFirmwareChunk>*,
                              api::FirmwareImage*) override;
  // Verifies and keeps a finished upload (the gRPC stream's and POST /v1/firmware's), by `who`.
  // Blocks the caller (not the store thread's other work for longer than the checks take).
  grpc::Status AddUpload(ImageUpload upload, const std::string& who, api::FirmwareImage* out);

 private:
  ApiDeps d_;
};

// The FirmwareImage message of a stored image.
void FirmwareImageToProto(const FirmwareImageRecord& r, api::FirmwareImage* out);

class TokensServiceImpl final : public api::TokensService::Service {
 public:
  explicit TokensServiceImpl(ApiDeps deps) : d_(deps) {}
  grpc::Status CreateToken(grpc::ServerContext*, const api::CreateTokenRequest*, api::CreateTokenResponse*) override;
  grpc::Status ListTokens(grpc::ServerContext*, const api::ListTokensRequest*, api::ListTokensResponse*) override;
  grpc::Status RevokeToken(grpc::ServerContext*, const api::RevokeTokenRequest*, google::protobuf::Empty*) override;

 private:
  ApiDeps d_;
};

}  // namespace uwb
