#include "daemon/store/validation.h"

#include <charconv>
#include <cmath>
#include <string>

#include "core/geometry/anchor_limits.h"

namespace uwb {

std::string QuoteForMessage(std::string_view value) {
  std::string out = "\"";
  for (char c : value.substr(0, 40)) {
    out += (c >= 0x20 && c < 0x7f) ? c : '?';
  }
  if (value.size() > 40) out += "...";
  out += "\"";
  return out;
}

Status ValidateAnchorId(std::string_view id) {
  if (id.empty()) return {StatusCode::kInvalidArgument, "anchor id is empty"};
  if (id.size() > kMaxAnchorIdLength) {
    return {StatusCode::kInvalidArgument,
            "anchor id " + QuoteForMessage(id) + " is " + std::to_string(id.size()) +
                " characters, at most " + std::to_string(kMaxAnchorIdLength) + " allowed"};
  }
  for (char c : id) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '.' || c == ':' || c == '-';
    if (!ok) {
      return {StatusCode::kInvalidArgument,
              "anchor id " + QuoteForMessage(id) + " has a character outside [A-Za-z0-9_.:-]"};
    }
  }
  return Status::Ok();
}

Status ValidateFinite(std::string_view field, double value) {
  if (std::isfinite(value)) return Status::Ok();
  return {StatusCode::kInvalidArgument,
          std::string(field) + " is not a finite number (" + std::to_string(value) + ")"};
}

std::string NumberForMessage(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

Status ValidateAnchorCoordinate(std::string_view field, double value_m) {
  const Status s = CheckAnchorCoordinate(value_m);
  if (s.ok()) return Status::Ok();
  return {StatusCode::kInvalidArgument,
          std::string(field) + ": " + s.message() + ", got " + NumberForMessage(value_m)};
}

Status ValidateAntennaDelay(std::string_view field, uint64_t ticks) {
  const Status s = CheckAnchorAntennaDelay(ticks);
  if (s.ok()) return Status::Ok();
  return {StatusCode::kInvalidArgument,
          std::string(field) + ": " + s.message() + ", got " + std::to_string(ticks)};
}

Status ValidateAnchorFields(const AnchorFields& fields) {
  if (Status s = ValidateAnchorId(fields.id); !s.ok()) return s;
  const std::string prefix = "anchor " + fields.id + ": ";
  for (auto [name, v] : {std::pair{"x_m", fields.x_m}, std::pair{"y_m", fields.y_m},
                         std::pair{"z_m", fields.z_m}}) {
    if (Status s = ValidateAnchorCoordinate(name, v); !s.ok()) return {s.code(), prefix + s.message()};
  }
  if (Status s = ValidateAntennaDelay("antenna_delay_ticks", fields.antenna_delay_ticks); !s.ok()) {
    return {s.code(), prefix + s.message()};
  }
  return Status::Ok();
}

Status ValidatePosition(const PositionRecord& p) {
  const std::string prefix = "position of tag " + std::to_string(p.tag_id) + " at t_ns " +
                             std::to_string(p.t_ns) + ": ";
  if (p.source != PositionSource::kServer && p.source != PositionSource::kTag) {
    return {StatusCode::kInvalidArgument, prefix + "source is neither server nor tag"};
  }
  const std::pair<const char*, double> values[] = {
      {"x_m", p.x_m},        {"y_m", p.y_m},        {"z_m", p.z_m},        {"cov_xx", p.cov_m2[0]},
      {"cov_xy", p.cov_m2[1]}, {"cov_xz", p.cov_m2[2]}, {"cov_yy", p.cov_m2[3]},
      {"cov_yz", p.cov_m2[4]}, {"cov_zz", p.cov_m2[5]}, {"quality", p.quality}};
  for (const auto& [name, v] : values) {
    if (Status s = ValidateFinite(name, v); !s.ok()) return {s.code(), prefix + s.message()};
  }
  return Status::Ok();
}

namespace {

// SiteBounds::Validate's "bounds: <reason>" as "site.bounds.floor: <reason>" (only the floor is
// left to it: counts and values are checked before).
std::string FloorReason(const char* message) {
  std::string m = message;
  if (m.rfind("bounds: ", 0) == 0) m = m.substr(8);
  if (m == "floor polygon edges cross each other") m = "edges cross each other";
  if (m == "the floor polygon has (almost) no area") m = "the polygon has (almost) no area";
  return "site.bounds.floor: " + m;
}

}  // namespace

Status ValidateSiteBounds(const SiteBounds& b) {
  if (b.vertex_count > kMaxBoundsVertices || b.vertex_count == 1 || b.vertex_count == 2) {
    return {StatusCode::kInvalidArgument, "site.bounds.floor: " + std::to_string(b.vertex_count) +
                                              " vertices, needs 0 (no floor bounds) or 3..16"};
  }
  for (size_t i = 0; i < b.vertex_count; ++i) {
    const std::string f = "site.bounds.floor[" + std::to_string(i) + "].";
    if (Status s = ValidateAnchorCoordinate(f + "x_m", b.vertices[i].x()); !s.ok()) return s;
    if (Status s = ValidateAnchorCoordinate(f + "y_m", b.vertices[i].y()); !s.ok()) return s;
  }
  if (b.has_height) {
    if (Status s = ValidateAnchorCoordinate("site.bounds.z_min_m", b.z_min_m); !s.ok()) return s;
    if (Status s = ValidateAnchorCoordinate("site.bounds.z_max_m", b.z_max_m); !s.ok()) return s;
    if (b.z_min_m > b.z_max_m) {
      return {StatusCode::kInvalidArgument, "site.bounds.z_min_m: " + NumberForMessage(b.z_min_m) +
                                                " is above z_max_m " + NumberForMessage(b.z_max_m)};
    }
  }
  if (Status s = b.Validate(); !s.ok()) return {StatusCode::kInvalidArgument, FloorReason(s.message())};
  SiteBounds narrowed = b;  // what a board decodes
  for (size_t i = 0; i < b.vertex_count; ++i) {
    narrowed.vertices[i] = Vector2(double(float(b.vertices[i].x())), double(float(b.vertices[i].y())));
  }
  narrowed.z_min_m = double(float(b.z_min_m));
  narrowed.z_max_m = double(float(b.z_max_m));
  if (Status s = narrowed.Validate(); !s.ok()) {
    return {StatusCode::kInvalidArgument,
            FloorReason(s.message()) + " (after rounding to float, as the boards get it)"};
  }
  return Status::Ok();
}

}  // namespace uwb
