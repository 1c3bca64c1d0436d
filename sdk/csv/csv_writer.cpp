#include "sdk/csv/csv_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

namespace uwb {

CsvWriter::~CsvWriter() { Close(); }

bool CsvWriter::Open(const std::string& path) {
  Close();
  name_ = path;
  error_ = CsvError();
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    error_.kind = CsvErrorKind::kIo;
    error_.file = path;
    error_.reason = std::string("cannot create: ") + std::strerror(errno);
    return false;
  }
  buffer_.resize(kBufferSize);
  used_ = 0;
  rows_ = 0;
  return true;
}

void CsvWriter::OpenString(std::string* out) {
  Close();
  name_ = "<string>";
  error_ = CsvError();
  sink_ = out;
  buffer_.resize(kBufferSize);
  used_ = 0;
  rows_ = 0;
}

void CsvWriter::Flush() {
  if (used_ == 0) return;
  if (sink_ != nullptr) {
    sink_->append(buffer_.data(), used_);
    used_ = 0;
    return;
  }
  if (fd_ < 0 || !error_.ok()) {
    used_ = 0;
    return;
  }
  size_t done = 0;
  while (done < used_) {
    const ssize_t n = ::write(fd_, buffer_.data() + done, used_ - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      error_.kind = CsvErrorKind::kIo;
      error_.file = name_;
      error_.reason = std::string("write failed: ") + std::strerror(errno);
      break;
    }
    done += static_cast<size_t>(n);
  }
  used_ = 0;
}

char* CsvWriter::Reserve(size_t n) {
  if (buffer_.size() - used_ < n) Flush();
  if (buffer_.size() < n) buffer_.resize(n);  // a very long text field
  return buffer_.data() + used_;
}

void CsvWriter::Separator() {
  if (row_started_) {
    *Reserve(1) = ',';
    ++used_;
  }
  row_started_ = true;
}

void CsvWriter::Text(std::string_view s) {
  Separator();
  const bool quote = s.find_first_of(",\"\r\n") != std::string_view::npos;
  if (!quote) {
    char* p = Reserve(s.size());
    std::memcpy(p, s.data(), s.size());
    used_ += s.size();
    return;
  }
  char* p = Reserve(2 * s.size() + 2);
  char* q = p;
  *q++ = '"';
  for (char c : s) {
    if (c == '"') *q++ = '"';
    *q++ = c;
  }
  *q++ = '"';
  used_ += static_cast<size_t>(q - p);
}

void CsvWriter::Int(int64_t v) {
  Separator();
  char* p = Reserve(kMaxField);
  used_ += static_cast<size_t>(std::to_chars(p, p + kMaxField, v).ptr - p);
}

void CsvWriter::Uint(uint64_t v) {
  Separator();
  char* p = Reserve(kMaxField);
  used_ += static_cast<size_t>(std::to_chars(p, p + kMaxField, v).ptr - p);
}

void CsvWriter::Fixed(double v, int decimals) {
  Separator();
  char* p = Reserve(kMaxField);
  if (!std::isfinite(v) || std::fabs(v) >= 1e15) {
    // Keep the field short and parseable by from_chars ("nan", "inf", or exponent form).
    const auto r = std::to_chars(p, p + kMaxField, v, std::chars_format::general, 17);
    used_ += static_cast<size_t>(r.ptr - p);
    return;
  }
  const auto r = std::to_chars(p, p + kMaxField, v, std::chars_format::fixed, decimals);
  used_ += static_cast<size_t>(r.ptr - p);
}

void CsvWriter::General(double v, int significant) {
  Separator();
  char* p = Reserve(kMaxField);
  const auto r = std::to_chars(p, p + kMaxField, v, std::chars_format::general, significant);
  used_ += static_cast<size_t>(r.ptr - p);
}

void CsvWriter::EndRow() {
  *Reserve(1) = '\n';
  ++used_;
  row_started_ = false;
  ++rows_;
}

bool CsvWriter::Close() {
  Flush();
  if (fd_ >= 0) {
    if (::close(fd_) != 0 && error_.ok()) {
      error_.kind = CsvErrorKind::kIo;
      error_.file = name_;
      error_.reason = std::string("close failed: ") + std::strerror(errno);
    }
    fd_ = -1;
  }
  sink_ = nullptr;
  return error_.ok();
}

}  // namespace uwb
