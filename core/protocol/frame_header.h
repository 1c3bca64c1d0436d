// FrameHeader: the fixed 20-byte little-endian header that starts every device-protocol datagram.
//
//   offset size field
//   0      2    magic "UW" (0x55 0x57)
//   2      1    protocol version (kProtocolVersion)
//   3      1    flags (kFlag*)
//   4      8    device id, u64 little-endian (the board's id in both directions)
//   12     8    message counter, u64 little-endian (per device and direction, strictly increasing)
//
// The header travels in clear; when the frame is sealed it is the AEAD's associated data, so any change
// to it fails authentication (core/protocol/frame_seal.h). Pure functions on caller buffers; no heap,
// thread-safe. See docs/protocol.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"

namespace uwb {

inline constexpr uint8_t kFrameMagic0 = 0x55;  // 'U'
inline constexpr uint8_t kFrameMagic1 = 0x57;  // 'W'
inline constexpr uint8_t kProtocolVersion = 2;  // 2: per-session keys (handshake.h)
inline constexpr size_t kFrameHeaderBytes = 20;

// Flag bits. Bits not listed here must be zero in protocol version 1.
inline constexpr uint8_t kFlagSealed = 0x01;    // payload is ChaCha20-Poly1305 ciphertext + 16-byte tag
inline constexpr uint8_t kFlagDownlink = 0x02;  // gateway -> board; clear for board -> gateway
inline constexpr uint8_t kFlagHello = 0x04;     // unsealed enrollment frame (payload: Uplink of Hello)
inline constexpr uint8_t kFlagsKnownV1 = kFlagSealed | kFlagDownlink | kFlagHello;

enum class Direction : uint8_t {
  kUplink = 0,    // board -> gateway
  kDownlink = 1,  // gateway -> board
};

struct FrameHeader {
  uint8_t version = kProtocolVersion;
  uint8_t flags = 0;
  uint64_t device_id = 0;
  uint64_t counter = 0;

  bool sealed() const { return (flags & kFlagSealed) != 0; }
  bool hello() const { return (flags & kFlagHello) != 0; }
  Direction direction() const {
    return (flags & kFlagDownlink) != 0 ? Direction::kDownlink : Direction::kUplink;
  }

  friend bool operator==(const FrameHeader&, const FrameHeader&) = default;
};

// Writes the 20 header bytes to out[0, 20). kResourceExhausted when `out` is shorter; the magic is
// always kFrameMagic; `header.version` and `header.flags` are written as given.
Status EncodeFrameHeader(const FrameHeader& header, std::span<uint8_t> out);

enum class HeaderError : uint8_t {
  kNone = 0,
  kTruncated,   // fewer than kFrameHeaderBytes bytes
  kBadMagic,    // bytes 0-1 are not "UW"
  kBadVersion,  // version byte != kProtocolVersion
};

// Parses the first 20 bytes of `in`, checking size, magic, version in that order. Flags are not
// judged here (FrameOpener does that). `*header` is written only on kNone.
HeaderError ParseFrameHeader(std::span<const uint8_t> in, FrameHeader* header);

// ParseFrameHeader as a Status: kInvalidArgument ("truncated", "bad magic") or kOutOfRange
// ("unsupported version").
Status DecodeFrameHeader(std::span<const uint8_t> in, FrameHeader* header);

}  // namespace uwb
