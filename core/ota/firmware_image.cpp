#include "core/ota/firmware_image.h"

#include <sodium.h>

#include <cstring>

namespace uwb::ota {
namespace {

static_assert(sizeof(crypto_hash_sha256_state) <= 128, "ImagePayloadHasher state too small");
static_assert(crypto_sign_PUBLICKEYBYTES == kReleasePublicKeyBytes);
static_assert(crypto_sign_SECRETKEYBYTES == kReleaseSecretKeyBytes);
static_assert(crypto_sign_BYTES == kSignatureBytes);
static_assert(crypto_hash_sha256_BYTES == kSha256Bytes);

void Put16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
void Put32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint16_t Get16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t Get32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

bool AllZero(const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (p[i] != 0) return false;
  }
  return true;
}

crypto_hash_sha256_state* StateOf(std::array<uint8_t, 128>& storage) {
  return reinterpret_cast<crypto_hash_sha256_state*>(storage.data());
}

}  // namespace

int CompareVersions(const FirmwareVersion& a, const FirmwareVersion& b) {
  if (a.major != b.major) return a.major < b.major ? -1 : 1;
  if (a.minor != b.minor) return a.minor < b.minor ? -1 : 1;
  if (a.patch != b.patch) return a.patch < b.patch ? -1 : 1;
  return 0;
}

Result<FirmwareVersion> ParseVersion(const char* text, size_t len) {
  uint32_t parts[3] = {0, 0, 0};
  int part = 0;
  size_t digits = 0;
  for (size_t i = 0; i < len; ++i) {
    const char c = text[i];
    if (c >= '0' && c <= '9') {
      if (digits > 0 && parts[part] == 0) {
        return Status(StatusCode::kInvalidArgument, "version: leading zero (want MAJOR.MINOR.PATCH)");
      }
      parts[part] = parts[part] * 10 + static_cast<uint32_t>(c - '0');
      if (parts[part] > 65535) {
        return Status(StatusCode::kInvalidArgument, "version: a part is above 65535");
      }
      ++digits;
    } else if (c == '.' && digits > 0 && part < 2) {
      ++part;
      digits = 0;
    } else {
      return Status(StatusCode::kInvalidArgument,
                    "version: not MAJOR.MINOR.PATCH with decimal numbers (e.g. 1.4.0)");
    }
  }
  if (part != 2 || digits == 0) {
    return Status(StatusCode::kInvalidArgument,
                  "version: not MAJOR.MINOR.PATCH with decimal numbers (e.g. 1.4.0)");
  }
  return FirmwareVersion{static_cast<uint16_t>(parts[0]), static_cast<uint16_t>(parts[1]),
                         static_cast<uint16_t>(parts[2])};
}

Result<size_t> FormatVersion(const FirmwareVersion& version, std::span<char> out) {
  if (out.size() < 18) return Status(StatusCode::kResourceExhausted, "version buffer too short");
  size_t n = 0;
  const uint16_t parts[3] = {version.major, version.minor, version.patch};
  for (int p = 0; p < 3; ++p) {
    char digits[5];
    int d = 0;
    uint16_t v = parts[p];
    do {
      digits[d++] = static_cast<char>('0' + v % 10);
      v = static_cast<uint16_t>(v / 10);
    } while (v != 0);
    while (d > 0) out[n++] = digits[--d];
    if (p < 2) out[n++] = '.';
  }
  out[n] = '\0';
  return n;
}

HeaderBytes EncodeImageHeader(const ImageHeader& header) {
  HeaderBytes b{};
  Put32(&b[0], kImageMagic);
  Put16(&b[4], kImageFormatVersion);
  Put16(&b[6], static_cast<uint16_t>(kImageHeaderBytes));
  Put16(&b[8], header.hardware_revision);
  Put16(&b[10], 0);
  Put32(&b[12], header.security_version);
  Put16(&b[16], header.version.major);
  Put16(&b[18], header.version.minor);
  Put16(&b[20], header.version.patch);
  Put16(&b[22], 0);
  Put32(&b[24], header.payload_size);
  std::memcpy(&b[28], header.payload_sha256.data(), kSha256Bytes);
  std::memcpy(&b[60], header.signer_key_id.data(), kKeyIdBytes);
  std::memcpy(&b[kSignatureOffset], header.signature.data(), kSignatureBytes);
  return b;
}

Result<ImageHeader> DecodeImageHeader(std::span<const uint8_t> bytes) {
  if (bytes.size() < kImageHeaderBytes) {
    return Status(StatusCode::kInvalidArgument, "image header: shorter than 160 bytes");
  }
  const uint8_t* b = bytes.data();
  if (Get32(&b[0]) != kImageMagic) {
    return Status(StatusCode::kDataLoss, "image header: bad magic (not a uwb-rtls firmware image)");
  }
  if (Get16(&b[4]) != kImageFormatVersion) {
    return Status(StatusCode::kDataLoss, "image header: unsupported format version");
  }
  if (Get16(&b[6]) != kImageHeaderBytes) {
    return Status(StatusCode::kDataLoss, "image header: header size is not 160");
  }
  if (Get16(&b[10]) != 0 || Get16(&b[22]) != 0 || !AllZero(&b[68], 28)) {
    return Status(StatusCode::kDataLoss, "image header: reserved bytes are not zero");
  }
  ImageHeader h;
  h.hardware_revision = Get16(&b[8]);
  h.security_version = Get32(&b[12]);
  h.version = {Get16(&b[16]), Get16(&b[18]), Get16(&b[20])};
  h.payload_size = Get32(&b[24]);
  if (h.payload_size == 0 || h.payload_size > kMaxPayloadBytes) {
    return Status(StatusCode::kDataLoss, "image header: payload size outside 1..16 MiB");
  }
  std::memcpy(h.payload_sha256.data(), &b[28], kSha256Bytes);
  std::memcpy(h.signer_key_id.data(), &b[60], kKeyIdBytes);
  std::memcpy(h.signature.data(), &b[kSignatureOffset], kSignatureBytes);
  return h;
}

KeyId ReleaseKeyId(const ReleasePublicKey& key) {
  Sha256 digest{};
  crypto_hash_sha256(digest.data(), key.data(), key.size());
  KeyId id{};
  std::memcpy(id.data(), digest.data(), kKeyIdBytes);
  return id;
}

Status GenerateReleaseKey(ReleasePublicKey* public_key, ReleaseSecretKey* secret_key) {
  if (sodium_init() < 0) return Status(StatusCode::kInternal, "libsodium did not initialise");
  crypto_sign_keypair(public_key->data(), secret_key->data());
  return Status::Ok();
}

ReleasePublicKey ReleasePublicKeyOf(const ReleaseSecretKey& secret_key) {
  ReleasePublicKey pk{};
  crypto_sign_ed25519_sk_to_pk(pk.data(), secret_key.data());
  return pk;
}

Status SignImageHeader(ImageHeader* header, const ReleaseSecretKey& secret_key) {
  header->signer_key_id = ReleaseKeyId(ReleasePublicKeyOf(secret_key));
  header->signature = {};
  const HeaderBytes bytes = EncodeImageHeader(*header);
  if (crypto_sign_detached(header->signature.data(), nullptr, bytes.data(), kSignedHeaderBytes,
                           secret_key.data()) != 0) {
    return Status(StatusCode::kInternal, "image signing failed");
  }
  return Status::Ok();
}

Status VerifyImageHeader(const ImageHeader& header, std::span<const ReleasePublicKey> trusted_keys) {
  const HeaderBytes bytes = EncodeImageHeader(header);
  for (const ReleasePublicKey& key : trusted_keys) {
    if (ReleaseKeyId(key) != header.signer_key_id) continue;
    if (crypto_sign_verify_detached(header.signature.data(), bytes.data(), kSignedHeaderBytes,
                                    key.data()) != 0) {
      return Status(StatusCode::kUnauthenticated, "image signature does not verify");
    }
    return Status::Ok();
  }
  return Status(StatusCode::kNotFound, "image signer is not a trusted release key");
}

ImagePayloadHasher::ImagePayloadHasher() { Reset(); }

void ImagePayloadHasher::Reset() { crypto_hash_sha256_init(StateOf(state_)); }

void ImagePayloadHasher::Update(std::span<const uint8_t> bytes) {
  crypto_hash_sha256_update(StateOf(state_), bytes.data(), bytes.size());
}

Sha256 ImagePayloadHasher::Finish() {
  Sha256 digest{};
  crypto_hash_sha256_final(StateOf(state_), digest.data());
  return digest;
}

Status CheckImageHeader(const ImageHeader& header, const ImageAcceptance& acceptance,
                        std::span<const ReleasePublicKey> trusted_keys) {
  if (header.hardware_revision != acceptance.hardware_revision) {
    return Status(StatusCode::kFailedPrecondition,
                  "image is for another hardware revision");
  }
  const Status signature = VerifyImageHeader(header, trusted_keys);
  if (!signature.ok()) return signature;
  if (header.security_version < acceptance.min_security_version) {
    return Status(StatusCode::kOutOfRange,
                  "anti-rollback: image security version is below the board's minimum");
  }
  return Status::Ok();
}

}  // namespace uwb::ota
