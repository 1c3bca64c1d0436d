#include "sdk/uwbctl/replay/anchors_csv.h"

#include <array>
#include <cmath>

#include "sdk/csv/csv_reader.h"

namespace uwb {
namespace {

constexpr std::array<CsvColumn, 5> kSchema = {
    {{"id", true}, {"x", true}, {"y", true}, {"z", true}, {"range_bias_m", false}}};
enum Column : size_t { kId, kX, kY, kZ, kBias };

bool ReadAll(CsvReader& r, AnchorSet* out, CsvError* error) {
  AnchorSet set;
  while (r.Next()) {
    const std::string_view id = r.Field(kId);
    if (id.empty()) {
      *error = r.Fail(kId, "empty anchor id");
      return false;
    }
    if (id.size() > kMaxAnchorIdLength) {
      *error = r.Fail(kId, "anchor id longer than " + std::to_string(kMaxAnchorIdLength) + " characters");
      return false;
    }
    if (set.Find(id) != kNoAnchor) {
      *error = r.Fail(kId, "duplicate anchor id '" + std::string(id) + "'");
      return false;
    }
    double x = 0, y = 0, z = 0, bias = 0;
    bool has_bias = false;
    if (!r.GetDouble(kX, &x) || !r.GetDouble(kY, &y) || !r.GetDouble(kZ, &z) ||
        !r.GetOptionalDouble(kBias, &bias, &has_bias)) {
      *error = r.error();
      return false;
    }
    if (set.table.size() >= kMaxAnchors) {
      *error = r.Fail(CsvReader::kNoColumn, "more than " + std::to_string(kMaxAnchors) + " anchors");
      return false;
    }
    const auto added = set.table.Add(static_cast<uint32_t>(set.ids.size()),
                                     Vector3(Scalar(x), Scalar(y), Scalar(z)), Scalar(has_bias ? bias : 0.0));
    if (!added.ok()) {
      *error = r.Fail(CsvReader::kNoColumn, added.status().message());
      return false;
    }
    set.ids.emplace_back(id);
  }
  if (r.has_error()) {
    *error = r.error();
    return false;
  }
  if (set.ids.empty()) {
    *error = r.Fail(CsvReader::kNoColumn, "no anchors", CsvErrorKind::kEmptyFile);
    error->line = 0;
    return false;
  }
  *out = std::move(set);
  return true;
}

}  // namespace

uint16_t AnchorSet::Find(std::string_view id) const {
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == id) return static_cast<uint16_t>(i);
  }
  return kNoAnchor;
}

bool LoadAnchorsCsv(const std::string& path, AnchorSet* out, CsvError* error) {
  CsvReader r;
  if (!r.Open(path, kSchema)) {
    *error = r.error();
    return false;
  }
  return ReadAll(r, out, error);
}

bool ParseAnchorsCsv(const std::string& name, std::string_view text, AnchorSet* out, CsvError* error) {
  CsvReader r;
  if (!r.OpenBuffer(name, text, kSchema)) {
    *error = r.error();
    return false;
  }
  return ReadAll(r, out, error);
}

}  // namespace uwb
