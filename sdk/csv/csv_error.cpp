#include "sdk/csv/csv_error.h"

namespace uwb {

const char* CsvErrorKindName(CsvErrorKind kind) {
  switch (kind) {
    case CsvErrorKind::kNone: return "none";
    case CsvErrorKind::kIo: return "io";
    case CsvErrorKind::kEmptyFile: return "empty_file";
    case CsvErrorKind::kBadHeader: return "bad_header";
    case CsvErrorKind::kMissingColumn: return "missing_column";
    case CsvErrorKind::kUnknownColumn: return "unknown_column";
    case CsvErrorKind::kFieldCount: return "field_count";
    case CsvErrorKind::kBadQuote: return "bad_quote";
    case CsvErrorKind::kEmptyField: return "empty_field";
    case CsvErrorKind::kNotANumber: return "not_a_number";
    case CsvErrorKind::kOutOfRange: return "out_of_range";
    case CsvErrorKind::kInvalidValue: return "invalid_value";
  }
  return "unknown";
}

std::string CsvError::ToString() const {
  std::string s = file;
  if (line != 0) {
    s += ':';
    s += std::to_string(line);
  }
  s += ": ";
  if (!column.empty()) {
    s += column;
    s += ": ";
  }
  s += reason;
  return s;
}

}  // namespace uwb
