// Survey CSV: the anchors file that `uwbd --survey FILE.csv` loads and `uwbsim --write-survey`
// writes.
//
// Format (read with sdk/csv's CsvReader, so its rules apply: header first, LF or CRLF, optional
// BOM, quoted fields, blank lines skipped, any column order, unknown columns are an error):
//   id,x,y,z[,antenna_delay][,device]
//   id             anchor id, 1..32 characters from [A-Za-z0-9_.:-], unique in the file
//   x, y, z        surveyed position, metres, site frame, finite, |v| <= 10000 (10 km; the limit
//                  every board enforces, core/geometry/anchor_limits.h)
//   antenna_delay  optional, DW3000 ticks 0..65535; empty = kDefaultAntennaDelayTicks at import
//   device         optional, id of the board at this anchor: decimal or 0x-prefixed hex u64; empty =
//                  none; unique in the file
// Errors: kInvalidArgument with "FILE:LINE: column: reason" (e.g. "site.csv:4: x: not a number
// 'abc'", "site.csv:3: x: beyond 10 km (|value| <= 10000 m), got \"1e308\""); kNotFound when the
// file cannot be read. ParseSurveyCsv works on any byte buffer (no file, no terminator needed).
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/common/status.h"
#include "daemon/store/store_types.h"

namespace uwb {

// `name` is the file name used in error messages. Each row's `line` is its line in the text.
Result<std::vector<SurveyRow>> ParseSurveyCsv(const std::string& name, std::string_view text);
Result<std::vector<SurveyRow>> LoadSurveyCsvFile(const std::string& path);

}  // namespace uwb
