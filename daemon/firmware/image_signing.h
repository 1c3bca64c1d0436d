// SignImage: a signed firmware image file (docs/formats.md, "Firmware image") from a raw payload,
// for `uwbctl firmware sign` and the tests. Uses core/ota's codec and signer.
// Requires ProtocolInit() (libsodium). Thread-safety: reentrant.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/common/status.h"
#include "core/ota/firmware_image.h"

namespace uwb {

struct ImageSigningParams {
  ota::FirmwareVersion version;
  uint16_t hardware_revision = 1;
  uint32_t security_version = 0;
};

// Header (payload size and SHA-256 from `payload`, signed by `secret_key`) followed by the payload.
// kInvalidArgument for an empty payload or one over ota::kMaxPayloadBytes.
Result<std::vector<uint8_t>> SignImage(std::span<const uint8_t> payload, const ImageSigningParams& params,
                                       const ota::ReleaseSecretKey& secret_key);

}  // namespace uwb
