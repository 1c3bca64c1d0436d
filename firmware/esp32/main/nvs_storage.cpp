#include "nvs_storage.h"

#include <cstdio>
#include <cstring>

namespace uwb::esp32 {
namespace {

constexpr const char* kNamespace = "uwb";

void ChunkKey(size_t chunk, char (&key)[8]) { std::snprintf(key, sizeof key, "blk%02u", unsigned(chunk)); }

}  // namespace

esp_err_t NvsStorage::Init() {
  esp_err_t err = nvs_open(kNamespace, NVS_READWRITE, &handle_);
  if (err != ESP_OK) return err;
  open_ = true;
  mirror_.fill(0xFF);
  for (size_t c = 0; c < kChunks; ++c) {
    char key[8];
    ChunkKey(c, key);
    size_t len = kChunkBytes;
    err = nvs_get_blob(handle_, key, mirror_.data() + c * kChunkBytes, &len);
    if (err == ESP_ERR_NVS_NOT_FOUND) continue;  // never written: erased
    if (err != ESP_OK) return err;
    if (len != kChunkBytes) return ESP_ERR_NVS_INVALID_LENGTH;
  }
  return ESP_OK;
}

esp_err_t NvsStorage::EraseAll() {
  if (!open_) return ESP_ERR_INVALID_STATE;
  for (size_t c = 0; c < kChunks; ++c) {
    char key[8];
    ChunkKey(c, key);
    const esp_err_t err = nvs_erase_key(handle_, key);
    if (err != ESP_OK && err != ESP_ERR_NVS_NOT_FOUND) return err;
  }
  mirror_.fill(0xFF);
  return nvs_commit(handle_);
}

Status NvsStorage::Read(size_t offset, uint8_t* out, size_t len) const {
  if (offset > kBytes || len > kBytes - offset) return Status(StatusCode::kOutOfRange, "nvs storage: read outside the region");
  std::memcpy(out, mirror_.data() + offset, len);
  return Status::Ok();
}

esp_err_t NvsStorage::CommitChunk(size_t chunk) {
  char key[8];
  ChunkKey(chunk, key);
  const esp_err_t err = nvs_set_blob(handle_, key, mirror_.data() + chunk * kChunkBytes, kChunkBytes);
  if (err != ESP_OK) return err;
  return nvs_commit(handle_);
}

Status NvsStorage::Write(size_t offset, const uint8_t* data, size_t len) {
  if (offset > kBytes || len > kBytes - offset) return Status(StatusCode::kOutOfRange, "nvs storage: write outside the region");
  if (!open_) return Status(StatusCode::kFailedPrecondition, "nvs storage: not initialised");
  if (len == 0) return Status::Ok();
  std::memcpy(mirror_.data() + offset, data, len);
  const size_t first = offset / kChunkBytes;
  const size_t last = (offset + len - 1) / kChunkBytes;
  for (size_t c = first; c <= last; ++c) {
    if (CommitChunk(c) != ESP_OK) {
      // The mirror is ahead of flash for this and later chunks; reload them so Read() tells the
      // truth (what a reboot would see).
      for (size_t r = c; r <= last; ++r) {
        char key[8];
        ChunkKey(r, key);
        size_t n = kChunkBytes;
        if (nvs_get_blob(handle_, key, mirror_.data() + r * kChunkBytes, &n) != ESP_OK) {
          std::memset(mirror_.data() + r * kChunkBytes, 0xFF, kChunkBytes);
        }
      }
      return Status(StatusCode::kUnavailable, "nvs storage: nvs_set_blob/nvs_commit failed (flash full or worn?)");
    }
  }
  return Status::Ok();
}

}  // namespace uwb::esp32
