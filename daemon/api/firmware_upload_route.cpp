#include "daemon/api/firmware_upload_route.h"

#include <spdlog/spdlog.h>

#include <memory>

#include "daemon/api/api_status.h"
#include "daemon/api/rest_binding.h"
#include "daemon/api/rest_gateway.h"

namespace uwb {
namespace {

HttpResponse Error(const HttpRequest& req, StatusCode code, std::string_view message) {
  if (code == StatusCode::kResourceExhausted) return JsonError(req, HttpStatus::payload_too_large, message);
  return RestError(req, GrpcCodeOf(code), message);
}

class UploadSink final : public HttpBodySink {
 public:
  UploadSink(ApiDeps deps, HttpRequest header, std::string who, ImageUpload upload)
      : d_(deps), header_(std::move(header)), who_(std::move(who)), upload_(std::move(upload)) {}

  bool Write(std::span<const uint8_t> bytes) override {
    error_ = upload_.Append(bytes);
    return error_.ok();
  }
  HttpResponse Refusal() override { return Error(header_, error_.code(), error_.message()); }

 private:
  void Complete(std::unique_ptr<HttpBodySink> self, HttpResponder respond) override {
    if (Status s = upload_.Finish(); !s.ok()) return respond(Error(header_, s.code(), s.message()));
    std::shared_ptr<HttpBodySink> keep(std::move(self));  // `this` lives in `keep` until answered
    FirmwareRepository* repo = d_.firmware;
    d_.store->Post([this, keep, repo, respond = std::move(respond)](Store& store) {
      Result<FirmwareImageRecord> r = repo->Add(store, std::move(upload_), who_);
      if (!r.ok()) {
        spdlog::warn("api: firmware upload by {} refused: {}", who_, r.status().ToString());
        return respond(Error(header_, r.status().code(), r.status().message()));
      }
      api::FirmwareImage image;
      FirmwareImageToProto(*r, &image);
      respond(JsonResponse(header_, HttpStatus::created, MessageToRestJson(image)));
    });
  }

  ApiDeps d_;
  HttpRequest header_;
  std::string who_;
  ImageUpload upload_;
  Status error_ = Status::Ok();
};

}  // namespace

void AddFirmwareUploadRoute(const ApiDeps& deps, HttpRouter* router) {
  router->AddStreamed(
      HttpVerb::post, "/v1/firmware", kMaxImageFileBytes,
      [deps](const HttpRequest& req, const RouteParams&, HttpResponse* refusal) -> std::unique_ptr<HttpBodySink> {
        std::string who;
        const auto auth = req.find(boost::beast::http::field::authorization);
        const grpc::Status st =
            auth == req.end()
                ? grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "missing bearer token (header \"Authorization: Bearer <token>\")")
                : AuthorizeBearer(deps, std::string_view(auth->value().data(), auth->value().size()), ApiRole::kOperator,
                                  &who);
        if (!st.ok()) {
          *refusal = RestError(req, st.error_code(), st.error_message());
          return nullptr;
        }
        const std::string_view type(req[boost::beast::http::field::content_type].data(),
                                    req[boost::beast::http::field::content_type].size());
        if (type.substr(0, type.find(';')) != "application/octet-stream") {
          *refusal = JsonError(req, HttpStatus::unsupported_media_type,
                               "POST /v1/firmware takes the image file as Content-Type: application/octet-stream, not '" +
                                   std::string(type) + "'");
          return nullptr;
        }
        if (deps.firmware == nullptr) {
          *refusal = RestError(req, grpc::StatusCode::UNAVAILABLE, "no firmware repository (the gateway is not running)");
          return nullptr;
        }
        if (req.has_content_length()) {
          const auto length = req.payload_size();
          if (length && *length > kMaxImageFileBytes) {
            *refusal = JsonError(req, HttpStatus::payload_too_large,
                                 "image is larger than " + std::to_string(kMaxImageFileBytes) +
                                     " bytes (160-byte header + at most 16 MiB of payload)");
            return nullptr;
          }
        }
        Result<ImageUpload> upload = deps.firmware->StartUpload();
        if (!upload.ok()) {
          *refusal = Error(req, upload.status().code(), upload.status().message());
          return nullptr;
        }
        return std::make_unique<UploadSink>(deps, req, std::move(who), std::move(upload).value());
      });
}

}  // namespace uwb
