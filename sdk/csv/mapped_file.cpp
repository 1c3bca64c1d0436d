#include "sdk/csv/mapped_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace uwb {

MappedFile::~MappedFile() { Release(); }

MappedFile::MappedFile(MappedFile&& other) noexcept { *this = std::move(other); }

MappedFile& MappedFile::operator=(MappedFile&& other) noexcept {
  if (this != &other) {
    Release();
    mapped_ = other.mapped_;
    buffer_ = std::move(other.buffer_);
    size_ = other.size_;
    data_ = mapped_ ? other.data_ : (size_ ? buffer_.data() : nullptr);
    other.data_ = nullptr;
    other.size_ = 0;
    other.mapped_ = false;
  }
  return *this;
}

void MappedFile::Release() {
  if (mapped_ && data_ != nullptr) munmap(const_cast<char*>(data_), size_);
  data_ = nullptr;
  size_ = 0;
  mapped_ = false;
  buffer_.clear();
}

bool MappedFile::Open(const std::string& path, std::string* error) {
  Release();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    *error = std::string("cannot open: ") + std::strerror(errno);
    return false;
  }
  struct stat st {};
  if (fstat(fd, &st) != 0) {
    *error = std::string("cannot stat: ") + std::strerror(errno);
    ::close(fd);
    return false;
  }
  if (S_ISDIR(st.st_mode)) {
    *error = "is a directory";
    ::close(fd);
    return false;
  }
  if (S_ISREG(st.st_mode) && st.st_size > 0) {
    const size_t n = static_cast<size_t>(st.st_size);
    void* p = mmap(nullptr, n, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p != MAP_FAILED) {
      madvise(p, n, MADV_SEQUENTIAL | MADV_WILLNEED);
      data_ = static_cast<const char*>(p);
      size_ = n;
      mapped_ = true;
      ::close(fd);
      return true;
    }
    // Fall through to plain reads (e.g. a file system without mmap support).
  }
  constexpr size_t kChunk = size_t{1} << 20;
  for (;;) {
    const size_t old = buffer_.size();
    buffer_.resize(old + kChunk);
    const ssize_t got = ::read(fd, buffer_.data() + old, kChunk);
    if (got < 0) {
      if (errno == EINTR) {
        buffer_.resize(old);
        continue;
      }
      *error = std::string("cannot read: ") + std::strerror(errno);
      ::close(fd);
      buffer_.clear();
      return false;
    }
    buffer_.resize(old + static_cast<size_t>(got));
    if (got == 0) break;
  }
  ::close(fd);
  size_ = buffer_.size();
  data_ = size_ ? buffer_.data() : nullptr;
  return true;
}

}  // namespace uwb
