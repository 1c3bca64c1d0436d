// CsvWriter: fast buffered CSV output (positions, synthetic logs).
//
// Host-only (sdk/). Numbers are formatted with std::to_chars into a 1 MiB buffer that is written
// with one write() when full; no allocation per row. Text fields are quoted only when they contain
// the delimiter, a quote, or a line break. Write errors are sticky: the first failure is kept in
// error() and later calls do nothing; Close() reports it.
// Ownership: owns its file descriptor (or appends to a caller-owned std::string with OpenString).
// Thread-safety: none.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "sdk/csv/csv_error.h"

namespace uwb {

class CsvWriter {
 public:
  CsvWriter() = default;
  ~CsvWriter();  // closes (errors are lost; call Close() to see them)
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  // Creates or truncates `path`. False on failure (see error()).
  bool Open(const std::string& path);
  // Appends everything to `*out` (caller-owned; must outlive the writer).
  void OpenString(std::string* out);

  // Fields of the current row; the delimiter is inserted automatically.
  void Text(std::string_view s);
  void Int(int64_t v);
  void Uint(uint64_t v);
  // Fixed notation with `decimals` digits after the point (e.g. positions at 4 = 0.1 mm).
  void Fixed(double v, int decimals);
  // Shortest form with at most `significant` significant digits (covariances, ratios).
  void General(double v, int significant);
  void EndRow();

  // Flushes and closes. False when any write failed.
  bool Close();
  bool ok() const { return error_.ok(); }
  const CsvError& error() const { return error_; }
  uint64_t rows() const { return rows_; }

 private:
  static constexpr size_t kBufferSize = size_t{1} << 20;
  static constexpr size_t kMaxField = 64;  // longest number we format
  char* Reserve(size_t n);
  void Separator();
  void Flush();

  int fd_ = -1;
  std::string* sink_ = nullptr;
  std::string name_;
  std::string buffer_;  // allocated once in Open
  size_t used_ = 0;
  bool row_started_ = false;
  uint64_t rows_ = 0;
  CsvError error_;
};

}  // namespace uwb
