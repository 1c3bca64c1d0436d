// SimStorage: in-memory hal::Storage with power-loss injection.
//
// Fresh storage reads 0xFF. ArmTear(n) makes the next Write() program only its first n bytes and
// fail with kUnavailable, as if power failed after byte n; a test sweeps n over every byte of a
// write to prove the firmware keeps its last good record. Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "firmware/hal/storage.h"

namespace uwb::sim {

class SimStorage final : public hal::Storage {
 public:
  explicit SimStorage(size_t size_bytes = 16 * 1024) : bytes_(size_bytes, 0xFF) {}

  size_t Size() const override { return bytes_.size(); }
  Status Read(size_t offset, uint8_t* out, size_t len) const override;
  Status Write(size_t offset, const uint8_t* data, size_t len) override;

  // The next Write() lands its first `bytes_before_power_loss` bytes and fails with kUnavailable
  // if that is fewer than it was asked to write (otherwise it completes). One-shot.
  void ArmTear(size_t bytes_before_power_loss) { tear_at_ = bytes_before_power_loss; }
  const std::vector<uint8_t>& bytes() const { return bytes_; }
  uint64_t bytes_written() const { return bytes_written_; }

 private:
  std::vector<uint8_t> bytes_;
  std::optional<size_t> tear_at_;
  uint64_t bytes_written_ = 0;
};

}  // namespace uwb::sim
