#include "daemon/firmware/image_upload.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace uwb {

Result<ImageUpload> ImageUpload::Create(const std::string& incoming_dir, uint64_t max_bytes) {
  std::string templ = incoming_dir + "/upload-XXXXXX";
  const int fd = ::mkostemp(templ.data(), O_CLOEXEC);
  if (fd < 0) {
    return Status(StatusCode::kUnavailable, "cannot create an upload file in " + incoming_dir + ": " + std::strerror(errno));
  }
  return ImageUpload(std::move(templ), fd, max_bytes);
}

ImageUpload::ImageUpload(ImageUpload&& o) noexcept
    : path_(std::move(o.path_)), fd_(std::exchange(o.fd_, -1)), max_bytes_(o.max_bytes_), size_(o.size_) {
  o.path_.clear();
}

ImageUpload& ImageUpload::operator=(ImageUpload&& o) noexcept {
  if (this != &o) {
    Discard();
    path_ = std::move(o.path_);
    o.path_.clear();
    fd_ = std::exchange(o.fd_, -1);
    max_bytes_ = o.max_bytes_;
    size_ = o.size_;
  }
  return *this;
}

ImageUpload::~ImageUpload() { Discard(); }

void ImageUpload::Discard() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!path_.empty()) ::unlink(path_.c_str());
  path_.clear();
}

Status ImageUpload::Append(std::span<const uint8_t> bytes) {
  if (fd_ < 0) return Status(StatusCode::kFailedPrecondition, "upload already finished");
  if (bytes.size() > max_bytes_ - size_) {
    size_ = max_bytes_ + 1;  // stays refused
    return Status(StatusCode::kResourceExhausted,
                  "image is larger than " + std::to_string(max_bytes_) + " bytes (160-byte header + at most " +
                      std::to_string(ota::kMaxPayloadBytes) + " bytes of payload)");
  }
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Status(StatusCode::kUnavailable, "writing " + path_ + ": " + std::strerror(errno));
    done += size_t(n);
  }
  size_ += bytes.size();
  return Status::Ok();
}

Status ImageUpload::Finish() {
  if (fd_ < 0) return Status(StatusCode::kFailedPrecondition, "upload already finished");
  const bool ok = ::fsync(fd_) == 0;
  const int err = errno;
  const bool closed = ::close(fd_) == 0;
  fd_ = -1;
  if (!ok || !closed) return Status(StatusCode::kUnavailable, "flushing " + path_ + ": " + std::strerror(err));
  return Status::Ok();
}

std::string ImageUpload::Release() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  return std::exchange(path_, std::string());
}

}  // namespace uwb
