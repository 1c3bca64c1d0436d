// MappedFile: the whole content of a file as one read-only byte range.
//
// Regular files are mmap()ed (MAP_PRIVATE, read-only, advised sequential); anything else (pipes,
// /dev/stdin, character devices) is read into an owned buffer in large chunks. Host-only (POSIX).
// Ownership: the MappedFile owns the mapping/buffer; views into data() are valid until it is
// destroyed or moved from. Thread-safety: const access from several threads is fine.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace uwb {

class MappedFile {
 public:
  MappedFile() = default;
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;

  // Opens and maps `path`. On failure returns false and sets *error to a reason such as
  // "cannot open: No such file or directory".
  bool Open(const std::string& path, std::string* error);

  std::string_view data() const { return {data_, size_}; }
  size_t size() const { return size_; }

 private:
  void Release();

  const char* data_ = nullptr;
  size_t size_ = 0;
  bool mapped_ = false;  // data_ is an mmap() region (else it points into buffer_ or is null)
  std::string buffer_;
};

}  // namespace uwb
