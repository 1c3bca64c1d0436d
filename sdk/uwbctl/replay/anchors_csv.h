// Anchor list of `uwbctl replay`: ANCHORS.csv with header `id,x,y,z[,range_bias_m]`.
//
// id: any non-empty string of at most kMaxAnchorIdLength bytes (e.g. "0x02"); duplicates are an
// error. x, y, z: site frame, metres. range_bias_m (optional): known constant bias of the anchor,
// metres (measured - true), used when FilterSettings::use_anchor_bias is set. At most kMaxAnchors
// anchors. Unknown columns are an error (see sdk/csv/csv_reader.h). Format: docs/formats.md.
// Host-only. Thread-safety: AnchorSet is a plain value; const use from several threads is fine.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/estimation/anchor_table.h"
#include "sdk/csv/csv_error.h"

namespace uwb {

inline constexpr size_t kMaxAnchorIdLength = 32;

struct AnchorSet {
  // ids[i] is the string id of table.at(i); table ids are the row indices 0, 1, ...
  std::vector<std::string> ids;
  AnchorTable table;

  // Dense index of `id`, or kNoAnchor. Linear scan (at most kMaxAnchors short strings).
  uint16_t Find(std::string_view id) const;
};

// Reads `path` into *out. On failure returns false and fills *error (file:line: reason).
bool LoadAnchorsCsv(const std::string& path, AnchorSet* out, CsvError* error);
// The same from text in memory; `name` is used in errors.
bool ParseAnchorsCsv(const std::string& name, std::string_view text, AnchorSet* out, CsvError* error);

}  // namespace uwb
