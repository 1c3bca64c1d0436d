#include "daemon/store/survey_csv.h"

#include <charconv>
#include <map>

#include "core/geometry/anchor_limits.h"
#include "daemon/store/validation.h"
#include "sdk/csv/csv_reader.h"

namespace uwb {
namespace {

enum Col : size_t { kId, kX, kY, kZ, kAntennaDelay, kDevice };
constexpr CsvColumn kSchema[] = {
    {"id", true}, {"x", true}, {"y", true}, {"z", true}, {"antenna_delay", false}, {"device", false}};

bool ParseDeviceId(std::string_view text, uint64_t* out) {
  int base = 10;
  if (text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
    text.remove_prefix(2);
    base = 16;
  }
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out, base);
  return ec == std::errc() && end == text.data() + text.size();
}

Status Bad(const CsvError& e) {
  return {e.kind == CsvErrorKind::kIo ? StatusCode::kNotFound : StatusCode::kInvalidArgument,
          e.ToString()};
}

Result<std::vector<SurveyRow>> ReadRows(CsvReader& reader) {
  std::vector<SurveyRow> rows;
  std::map<std::string, uint64_t, std::less<>> id_line;
  std::map<uint64_t, uint64_t> device_line;
  while (reader.Next()) {
    SurveyRow row;
    row.line = static_cast<int>(reader.line());
    row.id = std::string(reader.Field(kId));
    if (Status s = ValidateAnchorId(row.id); !s.ok()) return Bad(reader.Fail(kId, s.message()));
    if (auto [it, fresh] = id_line.try_emplace(row.id, reader.line()); !fresh) {
      return Bad(reader.Fail(kId, "anchor " + row.id + " appears twice (first on line " +
                                      std::to_string(it->second) + ")"));
    }
    if (!reader.GetDouble(kX, &row.x_m) || !reader.GetDouble(kY, &row.y_m) ||
        !reader.GetDouble(kZ, &row.z_m)) {
      return Bad(reader.error());
    }
    for (auto [col, v] : {std::pair{kX, row.x_m}, std::pair{kY, row.y_m}, std::pair{kZ, row.z_m}}) {
      const Status limit = CheckAnchorCoordinate(v);
      if (!limit.ok()) {
        return Bad(reader.Fail(col, std::string(limit.message()) + ", got " + QuoteForMessage(reader.Field(col)),
                               CsvErrorKind::kOutOfRange));
      }
    }
    if (reader.Has(kAntennaDelay) && !reader.Field(kAntennaDelay).empty()) {
      int64_t ticks = 0;
      if (!reader.GetInt64(kAntennaDelay, &ticks)) return Bad(reader.error());
      if (ticks < 0 || !CheckAnchorAntennaDelay(static_cast<uint64_t>(ticks)).ok()) {
        return Bad(reader.Fail(kAntennaDelay,
                               "antenna delay " + std::to_string(ticks) + " is outside 0..65535 ticks",
                               CsvErrorKind::kOutOfRange));
      }
      row.antenna_delay_ticks = static_cast<uint16_t>(ticks);
    }
    if (reader.Has(kDevice) && !reader.Field(kDevice).empty()) {
      uint64_t device = 0;
      if (!ParseDeviceId(reader.Field(kDevice), &device)) {
        return Bad(reader.Fail(kDevice, "not a device id " + QuoteForMessage(reader.Field(kDevice)) +
                                            " (decimal or 0x-hex u64)"));
      }
      if (auto [it, fresh] = device_line.try_emplace(device, reader.line()); !fresh) {
        return Bad(reader.Fail(kDevice, "device " + std::string(reader.Field(kDevice)) +
                                            " appears twice (first on line " +
                                            std::to_string(it->second) + ")"));
      }
      row.device_id = device;
    }
    rows.push_back(std::move(row));
  }
  if (reader.has_error()) return Bad(reader.error());
  return rows;
}

}  // namespace

Result<std::vector<SurveyRow>> ParseSurveyCsv(const std::string& name, std::string_view text) {
  CsvReader reader;
  if (!reader.OpenBuffer(name, text, kSchema)) return Bad(reader.error());
  return ReadRows(reader);
}

Result<std::vector<SurveyRow>> LoadSurveyCsvFile(const std::string& path) {
  CsvReader reader;
  if (!reader.Open(path, kSchema)) return Bad(reader.error());
  return ReadRows(reader);
}

}  // namespace uwb
