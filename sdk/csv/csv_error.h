// CsvError: what went wrong while reading or writing a CSV file, and where.
//
// Host-only (sdk/). A plain value: `kind` for programs that branch on the reason, `file`, `line` and
// `column` for people. ToString() gives the one-line form used on stderr:
//   "ranges.csv:1234: range_m: not a number 'abc'"
// (the line part is left out when line == 0, the column part when column is empty).
// Thread-safety: plain value.
#pragma once

#include <cstdint>
#include <string>

namespace uwb {

enum class CsvErrorKind : uint8_t {
  kNone = 0,
  kIo,             // cannot open / map / read / write the file
  kEmptyFile,      // no header line
  kBadHeader,      // empty or duplicate column name, too many columns
  kMissingColumn,  // a required column is not in the header
  kUnknownColumn,  // a header column the schema does not know (CsvOptions::unknown_columns = kError)
  kFieldCount,     // a row has a different number of fields than the header
  kBadQuote,       // malformed or unterminated quoted field
  kEmptyField,     // a required value is empty
  kNotANumber,     // a numeric field does not parse completely, or is not finite
  kOutOfRange,     // a number does not fit the target type
  kInvalidValue,   // the caller rejected a value (CsvReader::Fail)
};

// Short lower-case name, e.g. "not_a_number". Never null.
const char* CsvErrorKindName(CsvErrorKind kind);

struct CsvError {
  CsvErrorKind kind = CsvErrorKind::kNone;
  std::string file;    // the path or name the reader was opened with
  uint64_t line = 0;   // 1-based physical line (the header is line 1); 0 = not about a line
  std::string column;  // column name; empty = not about one field
  std::string reason;  // human-readable, e.g. "not a number 'abc'"

  bool ok() const { return kind == CsvErrorKind::kNone; }
  std::string ToString() const;
};

}  // namespace uwb
