// Sealing and opening of device-protocol frames with ChaCha20-Poly1305 (IETF, libsodium
// crypto_aead_chacha20poly1305_ietf_*).
//
// A sealed frame is   header (20 bytes, clear) | ciphertext (payload size) | tag (16 bytes).
// The 20 header bytes as they appear on the wire are the associated data, so the magic, version, flags,
// device id and counter are all authenticated. The 12-byte nonce is built from the header:
//   nonce[0..7]  = message counter, u64 little-endian
//   nonce[8]     = direction: 0x00 uplink (board -> gateway), 0x01 downlink (gateway -> board)
//   nonce[9..11] = 0x00
// Uplink and downlink already use different keys (session_keys.h); the direction byte keeps the two
// nonce spaces apart even if a deployment ever used one key for both. A (key, nonce) pair must never
// repeat: the sender's counter must strictly increase, across reboots too (docs/protocol.md).
//
// Requires ProtocolInit(). Output goes to caller buffers; no heap; thread-safe (no shared state).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "core/protocol/frame_header.h"
#include "core/protocol/session_keys.h"

namespace uwb {

inline constexpr size_t kNonceBytes = 12;
inline constexpr size_t kAeadTagBytes = 16;
inline constexpr size_t kSealOverheadBytes = kFrameHeaderBytes + kAeadTagBytes;  // 36

// Largest datagram either side sends or accepts: the IPv6 minimum MTU (1280) minus IPv6 and UDP
// headers, so a datagram is never fragmented on any path.
inline constexpr size_t kMaxDatagramBytes = 1232;
// Largest protobuf payload of a sealed frame.
inline constexpr size_t kMaxSealedPayloadBytes = kMaxDatagramBytes - kSealOverheadBytes;  // 1196

using Nonce = std::array<uint8_t, kNonceBytes>;

Nonce MakeNonce(uint64_t counter, Direction direction);

// Writes header | ciphertext | tag to `out` and returns the frame size (payload.size() + 36).
// REQUIRES: header.flags has kFlagSealed set and kFlagHello clear (else kInvalidArgument).
// kResourceExhausted if `out` is smaller than payload.size() + 36. `payload` may be exactly
// out[20, 20 + payload.size()) (sealing in place); any other overlap is undefined.
Result<size_t> SealFrame(const FrameHeader& header, std::span<const uint8_t> payload,
                         const SessionKey& key, std::span<uint8_t> out);

// Authenticates `frame` (header | ciphertext | tag) with `key` and writes the plaintext to
// `plaintext_out`, returning its size (frame.size() - 36).
//   kInvalidArgument   frame shorter than 36 bytes, header not parseable, or sealed flag clear
//   kResourceExhausted plaintext_out too small
//   kUnauthenticated   wrong key, wrong direction or any modified byte; plaintext_out is zeroed
// `plaintext_out` may be exactly frame[20, ...) (opening in place); any other overlap is undefined.
Result<size_t> OpenFrame(std::span<const uint8_t> frame, const SessionKey& key,
                         std::span<uint8_t> plaintext_out);

}  // namespace uwb
