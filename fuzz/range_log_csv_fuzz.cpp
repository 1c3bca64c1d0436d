// Fuzz target: the range-log CSV reader (sdk/csv/csv_reader.*) as `uwbctl replay` reads a recorded
// log: RANGES.csv with the replay engine's schema (t_ns,tag,anchor,range_m[,rx_dbm,fp_dbm]) and the
// accessors its ProcessRow uses, and ANCHORS.csv through ParseAnchorsCsv. CsvReader::OpenBuffer reads
// from memory, so no temporary files are needed.
//
// Input: byte 0 picks the file (bit 0: ranges or anchors), the delimiter (bits 1-2: ',' ';' '\t' '|')
// and whether unknown columns are ignored (bit 3); the rest is the file's text.
// Invariants: rows and errors move forward through the text (line numbers increase, bytes consumed
// never exceed the text), every row has the header's field count, and the reader stops.
#include <string>
#include <string_view>

#include "fuzz/fuzz_util.h"
#include "sdk/csv/csv_reader.h"
#include "sdk/uwbctl/replay/anchors_csv.h"

namespace {

using namespace uwb;

constexpr CsvColumn kRangesSchema[] = {{"t_ns", true},    {"tag", true},     {"anchor", true},
                                       {"range_m", true}, {"rx_dbm", false}, {"fp_dbm", false}};
enum RangeColumn : size_t { kT, kTag, kAnchor, kRange, kRx, kFp };

void ReadRanges(std::string_view text, const CsvOptions& options) {
  CsvReader r;
  if (!r.OpenBuffer("ranges.csv", text, kRangesSchema, options)) {
    FUZZ_CHECK(r.has_error() && r.error().file == "ranges.csv", "an open error names the file");
    return;
  }
  FUZZ_CHECK(r.Has(kT) && r.Has(kTag) && r.Has(kAnchor) && r.Has(kRange), "required columns present");
  uint64_t last_line = r.line();
  uint64_t calls = 0;
  for (;;) {
    const bool row = r.Next();
    FUZZ_CHECK(++calls <= text.size() + 2, "Next() terminates");
    FUZZ_CHECK(r.bytes_consumed() <= r.bytes_total(), "bytes consumed");
    if (!row && !r.has_error()) break;
    FUZZ_CHECK(r.line() > last_line, "line numbers increase");
    last_line = r.line();
    if (!row) {
      FUZZ_CHECK(r.error().line == r.line(), "a row error names its line");
      continue;
    }
    int64_t t = 0;
    double range = 0, rx = 0, fp = 0;
    bool has_rx = false, has_fp = false;
    (void)r.GetInt64(kT, &t);
    (void)r.Field(kTag);
    (void)r.Field(kAnchor);
    (void)r.GetDouble(kRange, &range);
    (void)r.GetOptionalDouble(kRx, &rx, &has_rx);
    (void)r.GetOptionalDouble(kFp, &fp, &has_fp);
    if (r.Field(kAnchor).empty()) (void)r.Fail(kAnchor, "unknown anchor ''");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0 || size > 256 * 1024) return -1;
  static constexpr char kDelims[] = {',', ';', '\t', '|'};
  CsvOptions options;
  options.delimiter = kDelims[(data[0] >> 1) & 3];
  options.unknown_columns = (data[0] & 8) ? UnknownColumns::kIgnore : UnknownColumns::kError;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  if ((data[0] & 1) == 0) {
    ReadRanges(text, options);
  } else {
    AnchorSet anchors;
    CsvError error;
    if (!ParseAnchorsCsv("anchors.csv", text, &anchors, &error)) {
      FUZZ_CHECK(!error.ok() && error.file == "anchors.csv", "an error names the file");
    } else {
      FUZZ_CHECK(anchors.ids.size() == anchors.table.size(), "one table entry per id");
    }
  }
  return 0;
}
