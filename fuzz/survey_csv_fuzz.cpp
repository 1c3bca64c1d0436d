// Fuzz target: the survey CSV import (daemon/store/survey_csv.*) that `uwbd --survey FILE.csv` and the
// API's survey upload run on operator-supplied text. ParseSurveyCsv parses from a buffer (sdk/csv's
// CsvReader::OpenBuffer), so no temporary files are needed.
// Invariants: an error names the file; accepted rows have valid ids (1..32 characters), finite
// positions, increasing line numbers and unique ids and devices.
#include <cmath>
#include <set>
#include <string>
#include <string_view>

#include "daemon/store/survey_csv.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace uwb;
  if (size > 256 * 1024) return -1;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const Result<std::vector<SurveyRow>> rows = ParseSurveyCsv("fuzz.csv", text);
  if (!rows.ok()) {
    FUZZ_CHECK(std::string(rows.status().message()).find("fuzz.csv") != std::string::npos, "an error names the file");
    return 0;
  }
  std::set<std::string> ids;
  std::set<uint64_t> devices;
  int64_t last_line = 0;
  for (const SurveyRow& r : *rows) {
    FUZZ_CHECK(!r.id.empty() && r.id.size() <= 32, "id length");
    FUZZ_CHECK(ids.insert(r.id).second, "unique ids");
    FUZZ_CHECK(!r.device_id || devices.insert(*r.device_id).second, "unique devices");
    FUZZ_CHECK(std::isfinite(r.x_m) && std::isfinite(r.y_m) && std::isfinite(r.z_m), "finite position");
    FUZZ_CHECK(static_cast<int64_t>(r.line) > last_line, "line numbers increase");
    last_line = static_cast<int64_t>(r.line);
  }
  return 0;
}
