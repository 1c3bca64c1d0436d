// Test helpers for daemon/firmware: a release key pair, signed images, a temporary state directory.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"
#include "daemon/firmware/image_signing.h"
#include "daemon/firmware/image_upload.h"

namespace uwb::firmware_test {

struct ReleaseKey {
  ota::ReleasePublicKey pub{};
  ota::ReleaseSecretKey secret{};
  ReleaseKey() {
    EXPECT_TRUE(ProtocolInit().ok());
    EXPECT_TRUE(ota::GenerateReleaseKey(&pub, &secret).ok());
  }
};

inline std::vector<uint8_t> Payload(size_t n, uint8_t seed = 7) {
  std::vector<uint8_t> p(n);
  uint32_t x = seed * 2654435761u + 1;
  for (auto& b : p) {
    x = x * 1103515245u + 12345u;
    b = uint8_t(x >> 16);
  }
  return p;
}

inline std::vector<uint8_t> Image(const ReleaseKey& key, const std::vector<uint8_t>& payload, uint16_t hw = 1,
                                  ota::FirmwareVersion version = {1, 2, 3}, uint32_t security = 1) {
  auto r = SignImage(payload, ImageSigningParams{version, hw, security}, key.secret);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : std::vector<uint8_t>{};
}

}  // namespace uwb::firmware_test
