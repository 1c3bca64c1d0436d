#include "firmware/sim/sim_storage.h"

#include <cstring>

namespace uwb::sim {

Status SimStorage::Read(size_t offset, uint8_t* out, size_t len) const {
  if (offset > bytes_.size() || len > bytes_.size() - offset) {
    return Status(StatusCode::kOutOfRange, "storage read outside the region");
  }
  if (len != 0) std::memcpy(out, bytes_.data() + offset, len);
  return Status::Ok();
}

Status SimStorage::Write(size_t offset, const uint8_t* data, size_t len) {
  if (offset > bytes_.size() || len > bytes_.size() - offset) {
    return Status(StatusCode::kOutOfRange, "storage write outside the region");
  }
  const size_t tear = tear_at_.value_or(len);
  tear_at_.reset();
  const size_t landed = tear < len ? tear : len;
  for (size_t i = 0; i < landed; ++i) {  // byte by byte, increasing addresses
    bytes_[offset + i] = data[i];
    ++bytes_written_;
  }
  if (landed < len) return Status(StatusCode::kUnavailable, "power lost during write");
  return Status::Ok();
}

}  // namespace uwb::sim
