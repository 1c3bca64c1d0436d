// NvsStorage: hal::Storage (the Board's kBoardStorageBytes region) over NVS blobs.
//
// The region is split into 256-byte chunks, each one NVS blob ("blk00", "blk01", ... in namespace
// "uwb"); a RAM copy serves Read(). Write() updates the touched chunks in increasing address order,
// one nvs_set_blob + nvs_commit each. NVS writes a blob atomically (old or new value after a power
// loss), so a torn Write() leaves a prefix of whole chunks: the hal::Storage contract, at chunk
// granularity, which the Board's RecordStore (two CRC-checked copies) is built for. A chunk never
// written reads as 0xFF (erased flash).
// Threading: one context (the firmware task). Memory: fixed; NVS itself allocates at nvs_set_blob.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "esp_err.h"
#include "firmware/app/board.h"
#include "firmware/hal/storage.h"
#include "nvs.h"

namespace uwb::esp32 {

class NvsStorage final : public hal::Storage {
 public:
  static constexpr size_t kChunkBytes = 256;
  static constexpr size_t kBytes = kBoardStorageBytes;
  static constexpr size_t kChunks = (kBytes + kChunkBytes - 1) / kChunkBytes;

  // Opens namespace "uwb" and loads every chunk. nvs_flash_init() must have run.
  esp_err_t Init();
  // Erases every chunk (factory reset from the console); the region reads 0xFF afterwards.
  esp_err_t EraseAll();

  size_t Size() const override { return kBytes; }
  Status Read(size_t offset, uint8_t* out, size_t len) const override;
  Status Write(size_t offset, const uint8_t* data, size_t len) override;

 private:
  esp_err_t CommitChunk(size_t chunk);

  nvs_handle_t handle_ = 0;
  bool open_ = false;
  std::array<uint8_t, kChunks * kChunkBytes> mirror_{};
};

}  // namespace uwb::esp32
