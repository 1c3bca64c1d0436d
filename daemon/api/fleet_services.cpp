// DevicesService and ConfigService: enrollment, roles, site settings, revisions, ack state.
#include <google/protobuf/util/json_util.h>

#include "core/protocol/session_keys.h"
#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"
#include "daemon/api/board_id.h"
#include "daemon/api/device_ota_convert.h"
#include "daemon/configpush/site_config.h"
#include "daemon/devices/short_address.h"
#include "daemon/ota/device_ota_table.h"

namespace uwb {

using api_util::Call;
using api_util::WaitGateway;

namespace {

constexpr const char* kSiteSettingKey = "site";

api::Role ToProto(std::optional<DeviceRole> r) {
  if (!r) return api::ROLE_UNSPECIFIED;
  return *r == DeviceRole::kAnchor ? api::ROLE_ANCHOR : api::ROLE_TAG;
}

std::optional<DeviceRole> FromProto(api::Role r) {
  switch (r) {
    case api::ROLE_TAG: return DeviceRole::kTag;
    case api::ROLE_ANCHOR: return DeviceRole::kAnchor;
    default: return std::nullopt;
  }
}

void ToProto(const DeviceRecord& d, api::Device* out) {
  out->set_id(d.device_id);
  out->set_role(ToProto(d.role));
  switch (d.state) {
    case DeviceState::kPending: out->set_state(api::DEVICE_STATE_PENDING); break;
    case DeviceState::kApproved: out->set_state(api::DEVICE_STATE_APPROVED); break;
    case DeviceState::kRejected: out->set_state(api::DEVICE_STATE_REJECTED); break;
  }
  out->set_key_fingerprint(FingerprintOf(d.public_key).data());
  out->set_firmware_version(d.firmware_version);
  out->set_antenna_delay_ticks(d.antenna_delay_ticks.value_or(0));
  out->set_hardware_revision(d.hardware_revision);
  out->set_last_seen_ms(d.last_seen_ms.value_or(0));
  out->set_has_short_address(d.short_address.has_value());
  out->set_short_address(d.short_address.value_or(0));
  out->set_acked_revision(d.acked_revision.value_or(0));
  out->set_last_result_revision(d.last_result_revision.value_or(0));
  out->set_last_config_refused(d.last_config_result == ConfigOutcome::kRefused);
  out->set_last_config_error(d.last_config_error.value_or(""));
  out->set_created_at_ms(d.created_at_ms);
}

// A device record with the board's latest OTA status (none when it sent none since start).
struct DeviceView {
  DeviceRecord record;
  std::optional<DeviceOtaStatus> ota;
};

// On the store thread: the OTA status of `id` in `table` (may be null).
std::optional<DeviceOtaStatus> OtaOf(const DeviceOtaTable* table, uint64_t id) {
  if (table == nullptr) return std::nullopt;
  const DeviceOtaStatus* s = table->Find(id);
  return s == nullptr ? std::nullopt : std::optional<DeviceOtaStatus>(*s);
}

void ToProto(const DeviceView& v, api::Device* out) {
  ToProto(v.record, out);
  if (v.ota) DeviceOtaToProto(*v.ota, out->mutable_ota());
}

grpc::Status CheckDeviceId(uint64_t id) { return id == 0 ? InvalidField("id", "required (non-zero)") : grpc::Status::OK; }

void ToProto(const ConfigRevision& r, api::ConfigRevision* out) {
  out->set_revision(r.revision);
  out->set_created_at_ms(r.created_at_ms);
  out->set_who(r.who);
  out->set_reason(r.reason);
  out->set_summary_json(r.summary_json);
  out->set_config_bytes(static_cast<uint32_t>(r.config.size()));
}

// Runs `change` (Store& -> Result<DeviceRecord>) on the store thread; *out = the device it returned.
// With the board's OTA status read on the same thread (ApiDeps::device_ota).
template <typename F>
grpc::Status DeviceFromStore(const ApiDeps& d, const std::string& what, F change, api::Device* out) {
  const DeviceOtaTable* table = d.device_ota;
  auto [st, r] = Call<Result<DeviceView>>(d, what, [table, change = std::move(change)](Store& s) -> Result<DeviceView> {
    Result<DeviceRecord> rec = change(s);
    if (!rec.ok()) return rec.status();
    const uint64_t id = rec->device_id;
    return DeviceView{std::move(rec).value(), OtaOf(table, id)};
  });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out);
  return grpc::Status::OK;
}

}  // namespace

// ---------------------------------------------------------------- devices

grpc::Status DevicesServiceImpl::Load(uint64_t id, api::Device* out) {
  return DeviceFromStore(d_, "get device", [id](Store& s) { return s.GetDevice(id); }, out);
}

grpc::Status DevicesServiceImpl::AfterGateway(uint64_t id, std::future<Result<ControlReply>> change, const std::string& what,
                                              api::DeviceResponse* out) {
  int64_t revision = 0;
  UWB_API_RETURN_IF_ERROR(WaitGateway(d_, std::move(change), what, &revision));
  out->set_config_revision(revision);
  return Load(id, out->mutable_device());
}

grpc::Status DevicesServiceImpl::ListDevices(grpc::ServerContext* ctx, const api::ListDevicesRequest* req,
                                             api::ListDevicesResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  std::optional<DeviceState> state;
  switch (req->state()) {
    case api::DEVICE_STATE_PENDING: state = DeviceState::kPending; break;
    case api::DEVICE_STATE_APPROVED: state = DeviceState::kApproved; break;
    case api::DEVICE_STATE_REJECTED: state = DeviceState::kRejected; break;
    case api::DEVICE_STATE_UNSPECIFIED: break;
    default: return InvalidField("state", "unknown value " + std::to_string(req->state()));
  }
  const DeviceOtaTable* table = d_.device_ota;
  auto [st, r] = Call<Result<std::vector<DeviceView>>>(
      d_, "list devices", [state, table](Store& s) -> Result<std::vector<DeviceView>> {
        Result<std::vector<DeviceRecord>> records = s.ListDevices(state);
        if (!records.ok()) return records.status();
        std::vector<DeviceView> views;
        views.reserve(records->size());
        for (DeviceRecord& rec : records.value()) {
          const uint64_t id = rec.device_id;
          views.push_back(DeviceView{std::move(rec), OtaOf(table, id)});
        }
        return views;
      });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const auto& dev : r->value()) ToProto(dev, out->add_devices());
  return grpc::Status::OK;
}

grpc::Status DevicesServiceImpl::GetDevice(grpc::ServerContext* ctx, const api::GetDeviceRequest* req,
                                           api::Device* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  UWB_API_RETURN_IF_ERROR(CheckDeviceId(req->id()));
  return Load(req->id(), out);
}

grpc::Status DevicesServiceImpl::ApproveDevice(grpc::ServerContext* ctx, const api::ApproveDeviceRequest* req,
                                               api::DeviceResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  UWB_API_RETURN_IF_ERROR(CheckDeviceId(req->id()));
  const uint64_t id = req->id();
  const std::optional<DeviceRole> role = FromProto(req->role());
  if (req->role() != api::ROLE_UNSPECIFIED && !role) return InvalidField("role", "unknown value");
  if (d_.gateway != nullptr) return AfterGateway(id, d_.gateway->ApproveDevice(id, role), "approve device", out);
  const auto approve = [id, role](Store& s) -> Result<DeviceRecord> {
    auto dev = s.GetDevice(id);
    if (!dev.ok()) return dev.status();
    if (dev.value().state == DeviceState::kApproved) {
      return Status(StatusCode::kFailedPrecondition, "device " + BoardIdText(id) + " is already approved");
    }
    auto all = s.ListDevices(DeviceState::kApproved);
    if (!all.ok()) return all.status();
    std::vector<uint16_t> used;
    for (const auto& d : all.value()) {
      if (d.short_address) used.push_back(*d.short_address);
    }
    const std::optional<uint16_t> addr = LowestFreeShortAddress(used);
    if (!addr) return Status(StatusCode::kResourceExhausted, "no free UWB short address");
    return s.ApproveDevice(id, *addr, role.value_or(dev.value().role.value_or(DeviceRole::kTag)));
  };
  return DeviceFromStore(d_, "approve device", approve, out->mutable_device());
}

grpc::Status DevicesServiceImpl::RejectDevice(grpc::ServerContext* ctx, const api::RejectDeviceRequest* req,
                                              api::DeviceResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  UWB_API_RETURN_IF_ERROR(CheckDeviceId(req->id()));
  const uint64_t id = req->id();
  if (d_.gateway != nullptr) return AfterGateway(id, d_.gateway->RejectDevice(id), "reject device", out);
  return DeviceFromStore(d_, "reject device", [id](Store& s) { return s.RejectDevice(id); }, out->mutable_device());
}

grpc::Status DevicesServiceImpl::SetDeviceRole(grpc::ServerContext* ctx, const api::SetDeviceRoleRequest* req,
                                               api::DeviceResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  UWB_API_RETURN_IF_ERROR(CheckDeviceId(req->id()));
  const std::optional<DeviceRole> role = FromProto(req->role());
  if (!role) return InvalidField("role", "required: ROLE_TAG or ROLE_ANCHOR");
  const uint64_t id = req->id();
  return DeviceFromStore(d_, "set device role", [id, role](Store& s) { return s.SetDeviceRole(id, *role); },
                         out->mutable_device());
}

grpc::Status DevicesServiceImpl::IdentifyDevice(grpc::ServerContext* ctx, const api::IdentifyDeviceRequest* req,
                                                api::CommandResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  UWB_API_RETURN_IF_ERROR(CheckDeviceId(req->id()));
  if (d_.gateway == nullptr) {
    api::Device dev;
    UWB_API_RETURN_IF_ERROR(Load(req->id(), &dev));
    return grpc::Status(grpc::StatusCode::UNAVAILABLE, "identify: no gateway core runs in this process");
  }
  const uint32_t duration_ms = req->duration_ms() == 0 ? 5000u : req->duration_ms();
  UWB_API_RETURN_IF_ERROR(WaitGateway(d_, d_.gateway->SendCommand(req->id(), BoardCommand::kIdentify, duration_ms),
                                      "identify device", nullptr));
  out->set_sent(true);
  return grpc::Status::OK;
}

grpc::Status DevicesServiceImpl::RebootDevice(grpc::ServerContext* ctx, const api::RebootDeviceRequest* req,
                                              api::CommandResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  UWB_API_RETURN_IF_ERROR(CheckDeviceId(req->id()));
  if (d_.gateway == nullptr) {
    api::Device dev;
    UWB_API_RETURN_IF_ERROR(Load(req->id(), &dev));
    return grpc::Status(grpc::StatusCode::UNAVAILABLE, "reboot: no gateway core runs in this process");
  }
  UWB_API_RETURN_IF_ERROR(WaitGateway(d_, d_.gateway->SendCommand(req->id(), BoardCommand::kReboot, req->delay_ms()),
                                      "reboot device", nullptr));
  out->set_sent(true);
  return grpc::Status::OK;
}

// ---------------------------------------------------------------- config

grpc::Status ConfigServiceImpl::ReadSettings(api::SettingsResponse* out) {
  struct Read {
    Result<SettingRecord> setting;
    Result<ConfigRevision> latest;
  };
  auto [st, r] = Call<Read>(d_, "get settings", [](Store& s) {
    return Read{s.GetSetting(kSiteSettingKey), s.LatestConfigRevision()};
  });
  UWB_API_RETURN_IF_ERROR(st);
  SiteSettings settings;
  if (r->setting.ok()) {
    if (const Status st = SiteSettingsFromJson(r->setting.value().value_json, &settings); !st.ok()) {
      return grpc::Status(grpc::StatusCode::INTERNAL, std::string("stored site settings: ") + st.message());
    }
  } else if (r->setting.status().code() != StatusCode::kNotFound) {
    return ToGrpc(r->setting.status());
  }
  google::protobuf::util::JsonParseOptions opts;
  opts.ignore_unknown_fields = true;
  const auto parsed =
      google::protobuf::util::JsonStringToMessage(SiteSettingsToJson(settings), out->mutable_settings(), opts);
  if (!parsed.ok()) return grpc::Status(grpc::StatusCode::INTERNAL, "site settings: " + parsed.ToString());
  if (r->latest.ok()) out->set_config_revision(r->latest.value().revision);
  return grpc::Status::OK;
}

grpc::Status ConfigServiceImpl::GetSettings(grpc::ServerContext* ctx, const api::GetSettingsRequest*,
                                            api::SettingsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  return ReadSettings(out);
}

grpc::Status ConfigServiceImpl::UpdateSettings(grpc::ServerContext* ctx, const api::UpdateSettingsRequest* req,
                                               api::SettingsResponse* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (!req->has_settings()) return InvalidField("settings", "required");
  // The message's JSON form is the gateway's settings JSON with only the members present.
  std::string patch;
  google::protobuf::util::JsonPrintOptions popts;
  popts.preserve_proto_field_names = true;
  if (!google::protobuf::util::MessageToJsonString(req->settings(), &patch, popts).ok()) {
    return grpc::Status(grpc::StatusCode::INTERNAL, "settings: cannot print");
  }
  api::SettingsResponse current;
  UWB_API_RETURN_IF_ERROR(ReadSettings(&current));
  std::string current_json;
  (void)google::protobuf::util::MessageToJsonString(current.settings(), &current_json, popts);
  SiteSettings merged;
  Status merge = SiteSettingsFromJson(current_json, &merged);
  if (merge.ok()) merge = SiteSettingsFromJson(patch, &merged);
  if (!merge.ok()) return grpc::Status(GrpcCodeOf(merge.code()), "settings." + std::string(merge.message()));
  if (d_.gateway != nullptr) {
    int64_t revision = 0;
    UWB_API_RETURN_IF_ERROR(WaitGateway(d_, d_.gateway->SetSiteSettings(patch), "update settings", &revision));
  } else {
    const std::string json = SiteSettingsToJson(merged);
    auto [st, r] = Call<Status>(d_, "update settings",
                                     [json, who](Store& s) { return s.SetSetting(kSiteSettingKey, json, who); });
    UWB_API_RETURN_IF_ERROR(st);
    UWB_API_RETURN_IF_ERROR(ToGrpc(*r));
  }
  return ReadSettings(out);
}

grpc::Status ConfigServiceImpl::ListRevisions(grpc::ServerContext* ctx, const api::ListRevisionsRequest* req,
                                              api::ListRevisionsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  const uint32_t limit = req->limit() == 0 ? 50 : std::min<uint32_t>(req->limit(), 1000);
  auto [st, r] = Call<Result<std::vector<ConfigRevision>>>(
      d_, "list revisions", [limit](Store& s) -> Result<std::vector<ConfigRevision>> {
        std::vector<ConfigRevision> revs;
        auto latest = s.LatestConfigRevision();
        if (!latest.ok()) {
          if (latest.status().code() == StatusCode::kNotFound) return revs;
          return latest.status();
        }
        const int64_t top = latest.value().revision;
        revs.push_back(std::move(latest.value()));
        for (int64_t n = top - 1; n >= 1 && revs.size() < limit; --n) {
          auto r = s.GetConfigRevision(n);
          if (r.ok()) revs.push_back(std::move(r.value()));
          else if (r.status().code() != StatusCode::kNotFound) return r.status();
        }
        return revs;
      });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const auto& rev : r->value()) ToProto(rev, out->add_revisions());
  return grpc::Status::OK;
}

grpc::Status ConfigServiceImpl::GetRevision(grpc::ServerContext* ctx, const api::GetRevisionRequest* req,
                                            api::ConfigRevision* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (req->revision() <= 0) return InvalidField("revision", "must be >= 1");
  const int64_t n = req->revision();
  auto [st, r] = Call<Result<ConfigRevision>>(d_, "get revision", [n](Store& s) { return s.GetConfigRevision(n); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out);
  return grpc::Status::OK;
}

grpc::Status ConfigServiceImpl::GetConfigStatus(grpc::ServerContext* ctx, const api::GetConfigStatusRequest*,
                                                api::GetConfigStatusResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  struct Read {
    Result<ConfigRevision> latest;
    Result<std::vector<DeviceRecord>> devices;
  };
  auto [st, r] = Call<Read>(d_, "config status", [](Store& s) {
    return Read{s.LatestConfigRevision(), s.ListDevices(DeviceState::kApproved)};
  });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->devices.ok()) return ToGrpc(r->devices.status());
  const int64_t latest = r->latest.ok() ? r->latest.value().revision : 0;
  out->set_latest_revision(latest);
  for (const auto& d : r->devices.value()) {
    api::BoardConfigState* b = out->add_boards();
    b->set_device_id(d.device_id);
    b->set_acked_revision(d.acked_revision.value_or(0));
    b->set_up_to_date(d.acked_revision.value_or(0) >= latest);
    b->set_refused(d.last_config_result == ConfigOutcome::kRefused);
    if (b->refused()) b->set_refused_revision(d.last_result_revision.value_or(0));
    b->set_error(d.last_config_error.value_or(""));
  }
  return grpc::Status::OK;
}

}  // namespace uwb
