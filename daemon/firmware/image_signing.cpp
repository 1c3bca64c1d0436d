#include "daemon/firmware/image_signing.h"

#include <string>

namespace uwb {

Result<std::vector<uint8_t>> SignImage(std::span<const uint8_t> payload, const ImageSigningParams& params,
                                       const ota::ReleaseSecretKey& secret_key) {
  if (payload.empty()) return Status(StatusCode::kInvalidArgument, "payload is empty");
  if (payload.size() > ota::kMaxPayloadBytes) {
    return Status(StatusCode::kInvalidArgument, "payload is " + std::to_string(payload.size()) +
                                                    " bytes, at most " + std::to_string(ota::kMaxPayloadBytes));
  }
  ota::ImageHeader h;
  h.hardware_revision = params.hardware_revision;
  h.security_version = params.security_version;
  h.version = params.version;
  h.payload_size = uint32_t(payload.size());
  ota::ImagePayloadHasher hasher;
  hasher.Update(payload);
  h.payload_sha256 = hasher.Finish();
  if (Status s = ota::SignImageHeader(&h, secret_key); !s.ok()) return s;
  const ota::HeaderBytes header = ota::EncodeImageHeader(h);
  std::vector<uint8_t> out(header.begin(), header.end());
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

}  // namespace uwb
