// FirmwareService: the firmware repository over gRPC (and REST through the annotations).
#include <spdlog/spdlog.h>

#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"
#include "daemon/app/state_dir.h"

namespace uwb {

using api_util::Call;

namespace {

grpc::Status NoRepository() {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, "no firmware repository (the gateway is not running)");
}

// Verifying 16 MiB (two SHA-256 passes) takes well under a second; give the store thread room.
constexpr std::chrono::seconds kUploadTimeout{30};

}  // namespace

void FirmwareImageToProto(const FirmwareImageRecord& r, api::FirmwareImage* out) {
  out->set_id(uint32_t(r.id));
  out->set_version(r.version);
  out->set_hardware_revision(r.hardware_revision);
  out->set_security_version(r.security_version);
  out->set_payload_size(r.payload_size);
  out->set_sha256(HexEncode(r.sha256.data(), r.sha256.size()));
  out->set_signer_key_id(HexEncode(r.signer_key_id.data(), r.signer_key_id.size()));
  out->set_uploaded_at_ms(r.uploaded_at_ms);
  out->set_uploaded_by(r.uploaded_by);
  out->set_size_bytes(uint32_t(ota::kImageHeaderBytes + r.payload_size));
}

grpc::Status FirmwareServiceImpl::ListFirmware(grpc::ServerContext* ctx, const api::ListFirmwareRequest*,
                                               api::ListFirmwareResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  FirmwareRepository* repo = d_.firmware;
  if (repo == nullptr) return NoRepository();
  auto [st, r] = Call<Result<std::vector<FirmwareImageRecord>>>(d_, "list firmware",
                                                                [repo](Store& s) { return repo->List(s); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const FirmwareImageRecord& i : r->value()) FirmwareImageToProto(i, out->add_images());
  return grpc::Status::OK;
}

grpc::Status FirmwareServiceImpl::GetFirmware(grpc::ServerContext* ctx, const api::GetFirmwareRequest* req,
                                              api::FirmwareImage* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  FirmwareRepository* repo = d_.firmware;
  if (repo == nullptr) return NoRepository();
  const int64_t id = req->id();
  auto [st, r] = Call<Result<FirmwareImageRecord>>(d_, "get firmware", [repo, id](Store& s) { return repo->Get(s, id); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  FirmwareImageToProto(r->value(), out);
  return grpc::Status::OK;
}

grpc::Status FirmwareServiceImpl::DeleteFirmware(grpc::ServerContext* ctx, const api::DeleteFirmwareRequest* req,
                                                 google::protobuf::Empty*) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  FirmwareRepository* repo = d_.firmware;
  if (repo == nullptr) return NoRepository();
  const int64_t id = req->id();
  auto [st, r] = Call<Status>(d_, "delete firmware", [repo, id](Store& s) { return repo->Delete(s, id); });
  UWB_API_RETURN_IF_ERROR(st);
  UWB_API_RETURN_IF_ERROR(ToGrpc(*r));
  spdlog::info("api: firmware image {} deleted by {}", id, who);
  return grpc::Status::OK;
}

grpc::Status FirmwareServiceImpl::UploadFirmware(grpc::ServerContext* ctx,
                                                 grpc::ServerReader<api::UploadFirmwareChunk>* reader,
                                                 api::FirmwareImage* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (d_.firmware == nullptr) return NoRepository();
  Result<ImageUpload> upload = d_.firmware->StartUpload();
  if (!upload.ok()) return ToGrpc(upload.status());
  api::UploadFirmwareChunk chunk;
  while (reader->Read(&chunk)) {
    const std::string& data = chunk.data();
    Status s = upload->Append({reinterpret_cast<const uint8_t*>(data.data()), data.size()});
    if (!s.ok()) return ToGrpc(s);
  }
  return AddUpload(std::move(upload).value(), who, out);
}

grpc::Status FirmwareServiceImpl::AddUpload(ImageUpload upload, const std::string& who, api::FirmwareImage* out) {
  FirmwareRepository* repo = d_.firmware;
  if (repo == nullptr) return NoRepository();
  if (Status s = upload.Finish(); !s.ok()) return ToGrpc(s);
  auto shared = std::make_shared<ImageUpload>(std::move(upload));
  std::optional<Result<FirmwareImageRecord>> r = RunOnStore<Result<FirmwareImageRecord>>(
      *d_.store, kUploadTimeout, [repo, shared, who](Store& s) { return repo->Add(s, std::move(*shared), who); });
  if (!r) return BackendTimeout("upload firmware");
  if (!r->ok()) {
    spdlog::warn("api: firmware upload by {} refused: {}", who, r->status().ToString());
    return ToGrpc(r->status());
  }
  FirmwareImageToProto(r->value(), out);
  return grpc::Status::OK;
}

}  // namespace uwb
