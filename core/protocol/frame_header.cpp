#include "core/protocol/frame_header.h"

namespace uwb {
namespace {

void PutU64(uint64_t v, uint8_t* p) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}

uint64_t GetU64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

Status EncodeFrameHeader(const FrameHeader& header, std::span<uint8_t> out) {
  if (out.size() < kFrameHeaderBytes) {
    return Status(StatusCode::kResourceExhausted, "frame header: output buffer too small");
  }
  out[0] = kFrameMagic0;
  out[1] = kFrameMagic1;
  out[2] = header.version;
  out[3] = header.flags;
  PutU64(header.device_id, &out[4]);
  PutU64(header.counter, &out[12]);
  return Status::Ok();
}

HeaderError ParseFrameHeader(std::span<const uint8_t> in, FrameHeader* header) {
  if (in.size() < kFrameHeaderBytes) return HeaderError::kTruncated;
  if (in[0] != kFrameMagic0 || in[1] != kFrameMagic1) return HeaderError::kBadMagic;
  if (in[2] != kProtocolVersion) return HeaderError::kBadVersion;
  header->version = in[2];
  header->flags = in[3];
  header->device_id = GetU64(&in[4]);
  header->counter = GetU64(&in[12]);
  return HeaderError::kNone;
}

Status DecodeFrameHeader(std::span<const uint8_t> in, FrameHeader* header) {
  switch (ParseFrameHeader(in, header)) {
    case HeaderError::kNone:
      return Status::Ok();
    case HeaderError::kTruncated:
      return Status(StatusCode::kInvalidArgument, "frame header: truncated");
    case HeaderError::kBadMagic:
      return Status(StatusCode::kInvalidArgument, "frame header: bad magic");
    case HeaderError::kBadVersion:
      break;
  }
  return Status(StatusCode::kOutOfRange, "frame header: unsupported version");
}

}  // namespace uwb
