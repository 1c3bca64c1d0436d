// Firmware image format for over-the-air updates (issue 14): a fixed 160-byte header followed by the
// payload (the application binary the boot loader starts). Spec: docs/formats.md, "Firmware image".
//
// Header (little-endian, kImageHeaderBytes = 160):
//   0 u32 magic 0x49425755 ("UWBI")     4 u16 format version (1)     6 u16 header size (160)
//   8 u16 hardware revision              10 u16 flags (0; reserved)
//   12 u32 security version (anti-rollback: a board refuses an image below its stored minimum)
//   16 u16 major  18 u16 minor  20 u16 patch  22 u16 reserved (0)     firmware version, semver
//   24 u32 payload size (bytes, 1..kMaxPayloadBytes)
//   28 u8[32] SHA-256 of the payload
//   60 u8[8]  signer key id: the first 8 bytes of SHA-256(release public key)
//   68 u8[28] reserved (0)
//   96 u8[64] Ed25519 signature (detached) over header bytes 0..95
// The signature covers the payload through its hash, so a board verifies the header before it
// downloads and the payload's hash as the bytes arrive (ImagePayloadHasher), without buffering it.
//
// Requires ProtocolInit() (libsodium) before signing or verifying. Values only, no heap, thread-safe.
// MCU-clean: the tag and anchor firmware verify images with it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"

namespace uwb::ota {

inline constexpr uint32_t kImageMagic = 0x49425755u;  // "UWBI" in file byte order
inline constexpr uint16_t kImageFormatVersion = 1;
inline constexpr size_t kImageHeaderBytes = 160;
inline constexpr size_t kSignedHeaderBytes = 96;       // bytes the signature covers
inline constexpr size_t kSignatureOffset = 96;
inline constexpr size_t kSha256Bytes = 32;
inline constexpr size_t kKeyIdBytes = 8;
inline constexpr size_t kReleasePublicKeyBytes = 32;   // Ed25519 public key
inline constexpr size_t kReleaseSecretKeyBytes = 64;   // Ed25519 secret key (libsodium layout)
inline constexpr size_t kSignatureBytes = 64;
inline constexpr uint32_t kMaxPayloadBytes = 16u * 1024u * 1024u;

using Sha256 = std::array<uint8_t, kSha256Bytes>;
using KeyId = std::array<uint8_t, kKeyIdBytes>;
using ReleasePublicKey = std::array<uint8_t, kReleasePublicKeyBytes>;
using ReleaseSecretKey = std::array<uint8_t, kReleaseSecretKeyBytes>;
using Signature = std::array<uint8_t, kSignatureBytes>;
using HeaderBytes = std::array<uint8_t, kImageHeaderBytes>;

struct FirmwareVersion {
  uint16_t major = 0;
  uint16_t minor = 0;
  uint16_t patch = 0;
};
// Orders by major, then minor, then patch.
int CompareVersions(const FirmwareVersion& a, const FirmwareVersion& b);
// "1.4.0" -> {1,4,0}; kInvalidArgument for anything else (no pre-release or build suffixes).
Result<FirmwareVersion> ParseVersion(const char* text, size_t len);
// Writes "major.minor.patch" and a NUL; returns the length without the NUL. kResourceExhausted if
// `out` is shorter than 18 bytes.
Result<size_t> FormatVersion(const FirmwareVersion& version, std::span<char> out);

struct ImageHeader {
  uint16_t hardware_revision = 0;
  uint32_t security_version = 0;
  FirmwareVersion version;
  uint32_t payload_size = 0;
  Sha256 payload_sha256{};
  KeyId signer_key_id{};
  Signature signature{};  // all zero until signed
};

// The header's bytes. The signature bytes are copied from `header.signature`.
HeaderBytes EncodeImageHeader(const ImageHeader& header);
// Structure only (magic, format version, header size, reserved fields, payload size); does not
// check the signature. kDataLoss naming the field for a malformed header, kInvalidArgument if
// `bytes` is shorter than kImageHeaderBytes.
Result<ImageHeader> DecodeImageHeader(std::span<const uint8_t> bytes);

// The key id of a release public key: the first 8 bytes of its SHA-256.
KeyId ReleaseKeyId(const ReleasePublicKey& key);

// A fresh Ed25519 release key pair (crypto_sign_keypair). kInternal if libsodium cannot initialise.
Status GenerateReleaseKey(ReleasePublicKey* public_key, ReleaseSecretKey* secret_key);
// The public key inside a libsodium Ed25519 secret key.
ReleasePublicKey ReleasePublicKeyOf(const ReleaseSecretKey& secret_key);

// Sets `header->signer_key_id` from the secret key's public half and signs bytes 0..95.
Status SignImageHeader(ImageHeader* header, const ReleaseSecretKey& secret_key);

// Checks the header's signature against the trusted keys: the key whose id matches
// `signer_key_id` must verify it. kNotFound ("image signer is not a trusted release key") when no
// key has that id, kUnauthenticated when the signature does not verify.
Status VerifyImageHeader(const ImageHeader& header, std::span<const ReleasePublicKey> trusted_keys);

// SHA-256 over the payload as it arrives, in any chunking. Fixed size, no heap.
class ImagePayloadHasher {
 public:
  ImagePayloadHasher();
  void Reset();
  void Update(std::span<const uint8_t> bytes);
  Sha256 Finish();  // the digest; the hasher must be Reset() before reuse

 private:
  alignas(8) std::array<uint8_t, 128> state_{};  // crypto_hash_sha256_state (104 bytes)
};

// The whole-image checks a board and the gateway's repository both make before accepting an
// image, in this order; the first failure is returned:
//   hardware revision (kFailedPrecondition, "hardware revision"),
//   signature (kNotFound / kUnauthenticated), security version below `min_security_version`
//   (kOutOfRange, "anti-rollback"). The payload hash is checked separately once the bytes are there.
struct ImageAcceptance {
  uint16_t hardware_revision = 0;
  uint32_t min_security_version = 0;
};
Status CheckImageHeader(const ImageHeader& header, const ImageAcceptance& acceptance,
                        std::span<const ReleasePublicKey> trusted_keys);

}  // namespace uwb::ota
