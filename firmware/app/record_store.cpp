#include "firmware/app/record_store.h"

#include <array>

namespace uwb {
namespace {

constexpr uint32_t kMagic = 0x46435755;

void Put32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t Get32(const uint8_t* p) {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}
// a is newer than b in serial-number arithmetic.
bool Newer(uint32_t a, uint32_t b) { return static_cast<int32_t>(a - b) > 0; }

}  // namespace

uint32_t Crc32(std::span<const uint8_t> data, uint32_t crc) {
  crc = ~crc;
  for (uint8_t byte : data) {
    crc ^= byte;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

RecordStore::SlotInfo RecordStore::Inspect(int slot) const {
  SlotInfo info;
  std::array<uint8_t, kRecordHeaderBytes> h{};
  const size_t base = SlotOffset(slot);
  if (!storage_->Read(base, h.data(), h.size()).ok()) return info;
  if (Get32(&h[0]) != kMagic) return info;
  const uint32_t len = Get32(&h[8]);
  if (len > max_payload()) return info;
  uint32_t crc = Crc32(std::span<const uint8_t>(&h[4], 8));
  std::array<uint8_t, 32> chunk{};
  for (size_t done = 0; done < len;) {
    const size_t n = len - done < chunk.size() ? len - done : chunk.size();
    if (!storage_->Read(base + kRecordHeaderBytes + done, chunk.data(), n).ok()) return info;
    crc = Crc32(std::span<const uint8_t>(chunk.data(), n), crc);
    done += n;
  }
  if (crc != Get32(&h[12])) return info;
  info.valid = true;
  info.seq = Get32(&h[4]);
  info.len = len;
  return info;
}

int RecordStore::Newest(SlotInfo* info) const {
  const SlotInfo a = Inspect(0), b = Inspect(1);
  if (a.valid && (!b.valid || !Newer(b.seq, a.seq))) {
    *info = a;
    return 0;
  }
  if (b.valid) {
    *info = b;
    return 1;
  }
  *info = SlotInfo{};
  return -1;
}

uint32_t RecordStore::sequence() const {
  SlotInfo info;
  Newest(&info);
  return info.seq;
}

Result<size_t> RecordStore::Load(std::span<uint8_t> out) const {
  SlotInfo info;
  const int slot = Newest(&info);
  if (slot < 0) return Status(StatusCode::kNotFound, "no valid record");
  if (info.len > out.size()) return Status(StatusCode::kResourceExhausted, "record buffer too small");
  const Status s = storage_->Read(SlotOffset(slot) + kRecordHeaderBytes, out.data(), info.len);
  if (!s.ok()) return s;
  return static_cast<size_t>(info.len);
}

Status RecordStore::Save(std::span<const uint8_t> payload) {
  if (payload.size() > max_payload()) return Status(StatusCode::kInvalidArgument, "record too large");
  SlotInfo info;
  const int newest = Newest(&info);
  const int target = newest == 0 ? 1 : 0;
  const uint32_t seq = newest < 0 ? 1 : info.seq + 1;
  // Header first, then the payload (two writes in address order).
  std::array<uint8_t, kRecordHeaderBytes> h{};
  Put32(&h[0], kMagic);
  Put32(&h[4], seq);
  Put32(&h[8], static_cast<uint32_t>(payload.size()));
  Put32(&h[12], Crc32(payload, Crc32(std::span<const uint8_t>(&h[4], 8))));
  // A power loss after the header but during the payload leaves new header + old payload bytes,
  // which fail the CRC like any other tear.
  Status s = storage_->Write(SlotOffset(target), h.data(), h.size());
  if (!s.ok()) return s;
  s = storage_->Write(SlotOffset(target) + kRecordHeaderBytes, payload.data(), payload.size());
  return s;
}

}  // namespace uwb
