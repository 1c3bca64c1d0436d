#include "sdk/csv/csv_reader.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <system_error>

namespace uwb {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t'; }

std::string_view Trim(std::string_view s) {
  size_t b = 0;
  size_t e = s.size();
  while (b < e && IsBlank(s[b])) ++b;
  while (e > b && IsBlank(s[e - 1])) --e;
  return s.substr(b, e - b);
}

// Quotes `s` for an error message, shortened to keep messages one line.
std::string Quoted(std::string_view s) {
  constexpr size_t kMax = 40;
  std::string out = "'";
  out.append(s.substr(0, kMax));
  if (s.size() > kMax) out += "...";
  out += "'";
  return out;
}

}  // namespace

bool CsvReader::SetError(CsvErrorKind kind, size_t c, std::string reason) {
  error_.kind = kind;
  error_.file = name_;
  error_.line = line_;
  error_.column = (c < schema_size_) ? std::string(schema_[c].name) : std::string();
  error_.reason = std::move(reason);
  return false;
}

const CsvError& CsvReader::Fail(size_t c, std::string reason, CsvErrorKind kind) {
  SetError(kind, c, std::move(reason));
  return error_;
}

bool CsvReader::Open(const std::string& path, std::span<const CsvColumn> schema,
                     const CsvOptions& options) {
  name_ = path;
  line_ = 0;
  std::string why;
  if (!file_.Open(path, &why)) {
    text_ = {};
    return SetError(CsvErrorKind::kIo, kNoColumn, std::move(why));
  }
  text_ = file_.data();
  return ReadHeader(schema, options);
}

bool CsvReader::OpenBuffer(const std::string& name, std::string_view text,
                           std::span<const CsvColumn> schema, const CsvOptions& options) {
  name_ = name;
  line_ = 0;
  file_ = MappedFile();
  text_ = text;
  return ReadHeader(schema, options);
}

int CsvReader::Split(const char* begin, const char* end) {
  const size_t len = static_cast<size_t>(end - begin);
  int n = 0;
  if (std::memchr(begin, '"', len) == nullptr) {
    // Fast path: no quotes on this line.
    const char* p = begin;
    for (;;) {
      const char* d = static_cast<const char*>(std::memchr(p, delimiter_, static_cast<size_t>(end - p)));
      const char* fe = d ? d : end;
      if (n < static_cast<int>(kMaxFields)) raw_[static_cast<size_t>(n)] = Trim({p, static_cast<size_t>(fe - p)});
      ++n;
      if (!d) break;
      p = d + 1;
    }
    return n;
  }
  // Quoted fields. Unescaped text goes to scratch_, reserved to the line length first so that
  // earlier views stay valid while later fields are appended.
  scratch_.clear();
  if (scratch_.capacity() < len) scratch_.reserve(len);
  const char* p = begin;
  for (;;) {
    while (p < end && IsBlank(*p)) ++p;
    std::string_view field;
    if (p < end && *p == '"') {
      ++p;
      const size_t start = scratch_.size();
      bool closed = false;
      while (p < end) {
        if (*p == '"') {
          if (p + 1 < end && p[1] == '"') {
            scratch_.push_back('"');
            p += 2;
            continue;
          }
          ++p;
          closed = true;
          break;
        }
        scratch_.push_back(*p++);
      }
      if (!closed) return -1;
      while (p < end && IsBlank(*p)) ++p;
      if (p < end && *p != delimiter_) return -1;  // text after the closing quote
      field = std::string_view(scratch_.data() + start, scratch_.size() - start);
    } else {
      const char* d = static_cast<const char*>(std::memchr(p, delimiter_, static_cast<size_t>(end - p)));
      const char* fe = d ? d : end;
      field = Trim({p, static_cast<size_t>(fe - p)});
      if (field.find('"') != std::string_view::npos) return -1;  // stray quote inside a field
      p = fe;
    }
    if (n < static_cast<int>(kMaxFields)) raw_[static_cast<size_t>(n)] = field;
    ++n;
    if (p >= end) break;
    ++p;  // delimiter
    if (p == end) {  // trailing delimiter: one more, empty field
      if (n < static_cast<int>(kMaxFields)) raw_[static_cast<size_t>(n)] = {};
      ++n;
      break;
    }
  }
  return n;
}

bool CsvReader::ReadHeader(std::span<const CsvColumn> schema, const CsvOptions& options) {
  error_ = CsvError();
  pos_ = 0;
  rows_ = 0;
  delimiter_ = options.delimiter;
  header_fields_ = 0;
  if (schema.size() > kMaxFields) {
    return SetError(CsvErrorKind::kBadHeader, kNoColumn, "schema has too many columns");
  }
  schema_size_ = schema.size();
  for (size_t i = 0; i < schema.size(); ++i) {
    schema_[i] = schema[i];
    file_index_[i] = -1;
    fields_[i] = {};
  }
  if (text_.size() >= 3 && std::memcmp(text_.data(), "\xEF\xBB\xBF", 3) == 0) pos_ = 3;

  // Header: the first line that is not blank.
  std::string_view header;
  while (pos_ < text_.size()) {
    const char* b = text_.data() + pos_;
    const char* nl = static_cast<const char*>(std::memchr(b, '\n', text_.size() - pos_));
    const char* e = nl ? nl : text_.data() + text_.size();
    pos_ = nl ? static_cast<size_t>(nl - text_.data()) + 1 : text_.size();
    ++line_;
    if (e > b && e[-1] == '\r') --e;
    header = Trim({b, static_cast<size_t>(e - b)});
    if (!header.empty()) break;
  }
  if (header.empty()) {
    line_ = 0;
    return SetError(CsvErrorKind::kEmptyFile, kNoColumn, "empty file (no header line)");
  }
  const int n = Split(header.data(), header.data() + header.size());
  if (n < 0) return SetError(CsvErrorKind::kBadQuote, kNoColumn, "header: malformed quoted field");
  if (n > static_cast<int>(kMaxFields)) {
    return SetError(CsvErrorKind::kBadHeader, kNoColumn,
                    "header has " + std::to_string(n) + " columns (at most " +
                        std::to_string(kMaxFields) + ")");
  }
  header_fields_ = static_cast<size_t>(n);
  for (size_t j = 0; j < header_fields_; ++j) {
    const std::string_view h = raw_[j];
    if (h.empty()) {
      return SetError(CsvErrorKind::kBadHeader, kNoColumn,
                      "header: column " + std::to_string(j + 1) + " has no name");
    }
    for (size_t k = 0; k < j; ++k) {
      if (raw_[k] == h) return SetError(CsvErrorKind::kBadHeader, kNoColumn, "header: duplicate column " + Quoted(h));
    }
    schema_index_[j] = -1;
    for (size_t c = 0; c < schema_size_; ++c) {
      if (schema_[c].name == h) {
        schema_index_[j] = static_cast<int>(c);
        file_index_[c] = static_cast<int>(j);
        break;
      }
    }
    if (schema_index_[j] < 0 && options.unknown_columns == UnknownColumns::kError) {
      std::string known;
      for (size_t c = 0; c < schema_size_; ++c) {
        if (c) known += ',';
        known += schema_[c].name;
      }
      return SetError(CsvErrorKind::kUnknownColumn, kNoColumn,
                      "header: unknown column " + Quoted(h) + " (known: " + known + ")");
    }
  }
  for (size_t c = 0; c < schema_size_; ++c) {
    if (schema_[c].required && file_index_[c] < 0) {
      return SetError(CsvErrorKind::kMissingColumn, kNoColumn,
                      "header: missing required column '" + std::string(schema_[c].name) + "'");
    }
  }
  return true;
}

bool CsvReader::Next() {
  error_.kind = CsvErrorKind::kNone;
  const char* const base = text_.data();
  const size_t size = text_.size();
  while (pos_ < size) {
    const char* b = base + pos_;
    const char* nl = static_cast<const char*>(std::memchr(b, '\n', size - pos_));
    const char* e = nl ? nl : base + size;
    pos_ = nl ? static_cast<size_t>(nl - base) + 1 : size;
    ++line_;
    if (e > b && e[-1] == '\r') --e;
    // Blank line?
    const char* q = b;
    while (q < e && IsBlank(*q)) ++q;
    if (q == e) continue;

    const int n = Split(b, e);
    if (n < 0) {
      return SetError(CsvErrorKind::kBadQuote, kNoColumn, "malformed quoted field");
    }
    if (static_cast<size_t>(n) != header_fields_) {
      return SetError(CsvErrorKind::kFieldCount, kNoColumn,
                      "expected " + std::to_string(header_fields_) + " fields, found " + std::to_string(n));
    }
    for (size_t j = 0; j < header_fields_; ++j) {
      const int c = schema_index_[j];
      if (c >= 0) fields_[static_cast<size_t>(c)] = raw_[j];
    }
    ++rows_;
    return true;
  }
  return false;
}

bool CsvReader::GetDouble(size_t c, double* out) {
  std::string_view s = Field(c);
  if (s.empty()) return SetError(CsvErrorKind::kEmptyField, c, "empty value");
  std::string_view digits = s;
  if (digits.size() > 1 && digits[0] == '+') digits.remove_prefix(1);
  double v = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (ec == std::errc::result_out_of_range) return SetError(CsvErrorKind::kOutOfRange, c, "number out of range " + Quoted(s));
  if (ec != std::errc() || ptr != digits.data() + digits.size() || !std::isfinite(v)) {
    return SetError(CsvErrorKind::kNotANumber, c, "not a number " + Quoted(s));
  }
  *out = v;
  return true;
}

bool CsvReader::GetInt64(size_t c, int64_t* out) {
  std::string_view s = Field(c);
  if (s.empty()) return SetError(CsvErrorKind::kEmptyField, c, "empty value");
  std::string_view digits = s;
  if (digits.size() > 1 && digits[0] == '+') digits.remove_prefix(1);
  int64_t v = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (ec == std::errc::result_out_of_range) return SetError(CsvErrorKind::kOutOfRange, c, "integer out of range " + Quoted(s));
  if (ec != std::errc() || ptr != digits.data() + digits.size()) {
    return SetError(CsvErrorKind::kNotANumber, c, "not an integer " + Quoted(s));
  }
  *out = v;
  return true;
}

bool CsvReader::GetOptionalDouble(size_t c, double* out, bool* present) {
  if (!Has(c) || Field(c).empty()) {
    *present = false;
    return true;
  }
  *present = true;
  return GetDouble(c, out);
}

}  // namespace uwb
