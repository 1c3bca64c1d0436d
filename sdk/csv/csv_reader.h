// CsvReader: a strict, fast reader for header-first CSV files (range logs, anchor and survey tables).
//
// Host-only (sdk/). Never throws; failures are reported as a CsvError (file, line, column, reason).
//
// Format accepted (documented for users in docs/formats.md):
// - Line 1 is the header. A UTF-8 byte-order mark before it is skipped. Lines end in LF or CRLF.
// - Fields are separated by `delimiter` (','); ASCII spaces/tabs around a field are trimmed.
// - A field may be double-quoted ("a,b"); a quote inside is written twice (""). A quoted field
//   cannot contain a line break.
// - Empty lines (after trimming) are skipped; they still count for line numbers.
// - Every data row must have exactly as many fields as the header (kFieldCount otherwise).
// - Header names are case-sensitive and trimmed. Duplicate or empty names are an error. A column not
//   in the schema is an error by default (catches typos such as "range_M" that would silently drop a
//   column); CsvOptions::unknown_columns = kIgnore accepts and skips it instead.
//
// Schema: the caller passes the columns it knows, each required or optional. Columns are addressed by
// their index in that schema (not by their position in the file), so the file may order them freely.
//
// Speed: the file is mmap()ed (MappedFile) and split in place with memchr; fields are string_views
// into the mapping. No allocation per row (only a scratch buffer for quoted fields with "" escapes,
// which grows to the longest such line once). Numbers are parsed with std::from_chars.
//
// Ownership: the reader owns the mapping; Field() views are valid until the next Next() call.
// With OpenBuffer the caller owns the text, which must outlive the reader.
// Thread-safety: none; one thread per reader.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "sdk/csv/csv_error.h"
#include "sdk/csv/mapped_file.h"

namespace uwb {

struct CsvColumn {
  std::string_view name;  // must outlive the reader (normally a literal)
  bool required = true;
};

enum class UnknownColumns : uint8_t {
  kError = 0,  // a header column that is not in the schema is a kUnknownColumn error
  kIgnore,     // such columns are accepted and skipped
};

struct CsvOptions {
  char delimiter = ',';
  UnknownColumns unknown_columns = UnknownColumns::kError;
};

class CsvReader {
 public:
  // Most fields a file row may have, and most columns a schema may have.
  static constexpr size_t kMaxFields = 64;

  CsvReader() = default;
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  // Opens `path` (used as the file name in errors), reads and checks the header against `schema`.
  // Returns false on failure; error() says why (kIo, kEmptyFile, kBadHeader, kMissingColumn,
  // kUnknownColumn). `schema` is copied (its names are views; see CsvColumn).
  bool Open(const std::string& path, std::span<const CsvColumn> schema, const CsvOptions& options = {});
  // Same for text in memory, named `name` in errors. The text is not copied.
  bool OpenBuffer(const std::string& name, std::string_view text, std::span<const CsvColumn> schema,
                  const CsvOptions& options = {});

  // Advances to the next data row. Returns true when a row is ready. Returns false at the end of the
  // input (has_error() false) or when the row is malformed (has_error() true: kFieldCount,
  // kBadQuote); the malformed line is consumed, so calling Next() again continues after it.
  // Next() clears a previous error.
  bool Next();

  bool has_error() const { return !error_.ok(); }
  const CsvError& error() const { return error_; }

  // Whether schema column `c` is in the file's header (always true for required columns).
  bool Has(size_t c) const { return c < schema_size_ && file_index_[c] >= 0; }
  // Text of schema column `c` in the current row, trimmed and unquoted; empty when absent.
  std::string_view Field(size_t c) const { return c < schema_size_ ? fields_[c] : std::string_view(); }

  // Numeric access to schema column `c` of the current row. On failure returns false and sets
  // error(): kEmptyField, kNotANumber (also for "nan"/"inf" and trailing characters) or kOutOfRange.
  bool GetDouble(size_t c, double* out);
  bool GetInt64(size_t c, int64_t* out);
  // For optional columns: an absent column or an empty field gives *present = false and true.
  bool GetOptionalDouble(size_t c, double* out, bool* present);

  // Records a caller-detected problem with column `c` of the current row (kInvalidValue unless
  // `kind` says otherwise) and returns the error, e.g. Fail(kAnchor, "unknown anchor 'A9'").
  // c == kNoColumn makes a row-level error.
  static constexpr size_t kNoColumn = static_cast<size_t>(-1);
  const CsvError& Fail(size_t c, std::string reason, CsvErrorKind kind = CsvErrorKind::kInvalidValue);

  const std::string& name() const { return name_; }
  // 1-based line number of the current row (of the header right after Open).
  uint64_t line() const { return line_; }
  // Data rows returned by Next() so far, and malformed rows it reported.
  uint64_t rows() const { return rows_; }
  // Bytes of input consumed so far / in total (for progress reporting).
  size_t bytes_consumed() const { return pos_; }
  size_t bytes_total() const { return text_.size(); }
  // Fields per row (the header's field count).
  size_t field_count() const { return header_fields_; }

 private:
  bool ReadHeader(std::span<const CsvColumn> schema, const CsvOptions& options);
  // Splits the line [begin, end) into raw_; returns the field count or -1 on a quote error.
  int Split(const char* begin, const char* end);
  bool SetError(CsvErrorKind kind, size_t c, std::string reason);

  MappedFile file_;
  std::string_view text_;
  size_t pos_ = 0;
  std::string name_;
  char delimiter_ = ',';
  uint64_t line_ = 0;
  uint64_t rows_ = 0;

  std::array<CsvColumn, kMaxFields> schema_{};
  size_t schema_size_ = 0;
  std::array<int, kMaxFields> file_index_{};   // schema column -> file column, -1 when absent
  std::array<int, kMaxFields> schema_index_{};  // file column -> schema column, -1 when ignored
  size_t header_fields_ = 0;

  std::array<std::string_view, kMaxFields> raw_{};     // file fields of the current line
  std::array<std::string_view, kMaxFields> fields_{};  // schema fields of the current row
  std::string scratch_;  // unescaped quoted fields; reserved per line so views stay valid

  CsvError error_;
};

}  // namespace uwb
