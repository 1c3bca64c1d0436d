// ImageUpload: an uploaded firmware image on its way into the repository, streamed to a temporary
// file in <state_dir>/firmware/incoming/ (never held in memory whole), with a hard size limit.
//
// The REST route (POST /v1/firmware) and the gRPC UploadFirmware stream both write through one of
// these, then hand it to FirmwareRepository::Add, which verifies and keeps or deletes the file.
// An upload that is destroyed without being handed over deletes its temporary file.
// Thread-safety: none; one upload is written by one thread at a time (it may move between threads).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "core/common/status.h"
#include "core/ota/firmware_image.h"

namespace uwb {

// The largest image file the repository takes: the header plus the largest payload the format allows.
inline constexpr uint64_t kMaxImageFileBytes = ota::kImageHeaderBytes + ota::kMaxPayloadBytes;

class ImageUpload {
 public:
  // Creates a fresh temporary file in `incoming_dir` (which must exist). kUnavailable naming the
  // directory and errno on failure.
  static Result<ImageUpload> Create(const std::string& incoming_dir, uint64_t max_bytes = kMaxImageFileBytes);
  ImageUpload(ImageUpload&& other) noexcept;
  ImageUpload& operator=(ImageUpload&& other) noexcept;
  ImageUpload(const ImageUpload&) = delete;
  ImageUpload& operator=(const ImageUpload&) = delete;
  ~ImageUpload();  // closes and deletes the file unless Release()d

  // Appends bytes. kResourceExhausted ("image is larger than N bytes") once the total would exceed
  // the limit (nothing more is written; the upload is then useless), kUnavailable on a write error.
  Status Append(std::span<const uint8_t> bytes);
  // Flushes to disk (fsync) and closes the file. kUnavailable on failure.
  Status Finish();

  uint64_t size() const { return size_; }
  const std::string& path() const { return path_; }
  // Gives up ownership of the file (the caller renames or deletes it); returns its path.
  std::string Release();

 private:
  ImageUpload(std::string path, int fd, uint64_t max_bytes) : path_(std::move(path)), fd_(fd), max_bytes_(max_bytes) {}
  void Discard();

  std::string path_;
  int fd_ = -1;
  uint64_t max_bytes_ = 0;
  uint64_t size_ = 0;
};

}  // namespace uwb
