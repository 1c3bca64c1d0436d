// FirmwareRepository: uwbd's signed firmware images (issue 14; docs/api.md "Firmware").
//
// Blobs: <state_dir>/firmware/<sha256 of the whole file, hex>.uwbi (header + payload as uploaded),
// written to firmware/incoming/ first (ImageUpload), fsynced, then renamed into place and the
// directory fsynced. Metadata: the store's firmware_images table (migration 8). The row is written
// after the blob is in place and deleted before the blob is, so a crash leaves at worst an
// unreferenced blob or upload file, which Open() removes.
//
// Add() checks, in this order, and refuses with kInvalidArgument "firmware image refused: <why>"
// (nothing is kept):
//   the header's structure (DecodeImageHeader's reason), the hardware revision is one of
//   `hardware_revisions`, the signer is a trusted release key and the signature verifies
//   (CheckImageHeader's reasons), the file holds exactly header + payload_size bytes ("truncated"
//   or "bytes after the payload"), the payload's SHA-256 equals the header's. The same file again
//   is kAlreadyExists naming the image.
// Delete() is kFailedPrecondition while `in_use(id)` (a rollout uses the image), kNotFound for an
// unknown id.
//
// Thread-safety: Add, List, Get and Delete take the Store and run on its thread (one at a time).
// FindImage and ReadImage (FirmwareImageSource, for the ChunkServer on the core thread) may run on
// any thread at the same time: the index of servable images is behind a mutex.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/ota/firmware_image.h"
#include "daemon/firmware/image_upload.h"
#include "daemon/store/store.h"

namespace uwb {

// An image the gateway can serve to boards.
struct StoredImage {
  uint32_t id = 0;
  uint32_t size_bytes = 0;      // whole file: 160-byte header + payload
  ota::HeaderBytes header{};    // the file's first 160 bytes
  std::string version;          // "MAJOR.MINOR.PATCH"
  ota::Sha256 payload_sha256{};
  std::string path;             // the blob
};

// The read side the ChunkServer uses.
class FirmwareImageSource {
 public:
  virtual ~FirmwareImageSource() = default;
  virtual std::optional<StoredImage> FindImage(uint32_t id) const = 0;
  // Bytes [offset, offset + out.size()) of the image file into `out`; returns how many were read
  // (fewer at the end). kNotFound for an unknown image, kUnavailable on a read error.
  virtual Result<size_t> ReadImage(uint32_t id, uint32_t offset, std::span<uint8_t> out) const = 0;
};

struct FirmwareRepositoryOptions {
  // Images must be signed by one of these (uwbd setting ota_release_keys). Empty: every upload is
  // refused ("no trusted release keys configured").
  std::vector<ota::ReleasePublicKey> trusted_keys;
  // Hardware revisions this site's boards have (setting ota_hardware_revisions).
  std::vector<uint16_t> hardware_revisions{1};
  // True while a rollout uses the image (the rollout engine's). Unset: never in use. Called on the
  // store thread (inside Delete): it must be thread-safe.
  std::function<bool(uint32_t image_id)> in_use;
  // Largest accepted file (header + payload).
  uint64_t max_file_bytes = kMaxImageFileBytes;
};

class FirmwareRepository final : public FirmwareImageSource {
 public:
  // Creates <state_dir>/firmware and firmware/incoming (0700) if absent, removes leftover uploads
  // and unreferenced blobs, and indexes the stored images. An image whose blob is missing or of the
  // wrong size is listed but not served (logged). Errors: kUnavailable naming the directory, or the
  // store's.
  static Result<std::unique_ptr<FirmwareRepository>> Open(const std::string& state_dir,
                                                          FirmwareRepositoryOptions options, Store& store);
  ~FirmwareRepository() override;

  // A new upload file in firmware/incoming/ with the size limit. Any thread.
  Result<ImageUpload> StartUpload() const;
  // Verifies the finished upload (see above) and keeps it. `who` goes to uploaded_by.
  Result<FirmwareImageRecord> Add(Store& store, ImageUpload upload, const std::string& who);
  Result<std::vector<FirmwareImageRecord>> List(Store& store) const;
  Result<FirmwareImageRecord> Get(Store& store, int64_t id) const;
  Status Delete(Store& store, int64_t id);
  // Replaces the in-use predicate (the rollout engine sets it when it starts). Any thread.
  void set_in_use(std::function<bool(uint32_t image_id)> in_use) {
    std::lock_guard lock(mu_);
    options_.in_use = std::move(in_use);
  }

  // FirmwareImageSource
  std::optional<StoredImage> FindImage(uint32_t id) const override;
  Result<size_t> ReadImage(uint32_t id, uint32_t offset, std::span<uint8_t> out) const override;

  const std::string& dir() const { return dir_; }

 private:
  FirmwareRepository(std::string dir, FirmwareRepositoryOptions options);
  Result<ota::ImageHeader> Verify(const std::string& path, uint64_t size, ota::Sha256* file_sha256) const;
  Status Index(const FirmwareImageRecord& record);  // opens the blob, reads the header

  struct Entry {
    StoredImage image;
    int fd = -1;
  };
  std::string dir_;       // <state_dir>/firmware
  std::string incoming_;  // <state_dir>/firmware/incoming
  FirmwareRepositoryOptions options_;
  mutable std::mutex mu_;
  std::map<uint32_t, Entry> index_;  // guarded by mu_ (as is options_.in_use)
};

}  // namespace uwb
