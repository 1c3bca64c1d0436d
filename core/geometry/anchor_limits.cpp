#include "core/geometry/anchor_limits.h"

#include <cmath>

namespace uwb {
namespace {

constexpr const char* kNotFinite = "not a finite number";

Status Bad(const char* message) { return Status(StatusCode::kInvalidArgument, message); }

// Static "<field>: <reason>" messages, per field.
struct FieldMessages {
  const char* not_finite;
  const char* beyond;
};
constexpr FieldMessages kX{"x_m: not a finite number", "x_m: beyond 10 km (|x_m| <= 10000 m)"};
constexpr FieldMessages kY{"y_m: not a finite number", "y_m: beyond 10 km (|y_m| <= 10000 m)"};
constexpr FieldMessages kZ{"z_m: not a finite number", "z_m: beyond 10 km (|z_m| <= 10000 m)"};
constexpr FieldMessages kBias{"range_bias_m: not a finite number",
                              "range_bias_m: beyond 10 m (|range_bias_m| <= 10 m)"};

Status Bounded(double v, double limit, const char* not_finite, const char* beyond) {
  if (!std::isfinite(v)) return Bad(not_finite);
  if (std::fabs(v) > limit) return Bad(beyond);
  return Status::Ok();
}

}  // namespace

Status CheckAnchorCoordinate(double v_m) {
  return Bounded(v_m, kMaxAnchorCoordinateM, kNotFinite, "beyond 10 km (|value| <= 10000 m)");
}

Status CheckAnchorAntennaDelay(uint64_t ticks) {
  return ticks > kMaxAntennaDelayTicks ? Bad("above 65535 (a 16-bit register)") : Status::Ok();
}

Status CheckAnchorRangeBias(double bias_m) {
  return Bounded(bias_m, kMaxAnchorRangeBiasM, kNotFinite, "beyond 10 m (|value| <= 10 m)");
}

Status CheckShortAddress(uint64_t address) {
  return address == 0 || address >= 0xFFFF ? Bad("outside 1..65534 (0 is none, 0xffff is broadcast)") : Status::Ok();
}

const char* AnchorFieldName(AnchorField field) {
  switch (field) {
    case AnchorField::kNone: return "";
    case AnchorField::kX: return "x_m";
    case AnchorField::kY: return "y_m";
    case AnchorField::kZ: return "z_m";
    case AnchorField::kAntennaDelay: return "antenna_delay_ticks";
    case AnchorField::kRangeBias: return "range_bias_m";
  }
  return "";
}

AnchorVerdict CheckAnchorValues(const AnchorValues& v) {
  const struct {
    AnchorField field;
    double value_m;
    const FieldMessages& messages;
  } coordinates[] = {{AnchorField::kX, v.x_m, kX}, {AnchorField::kY, v.y_m, kY}, {AnchorField::kZ, v.z_m, kZ}};
  for (const auto& c : coordinates) {
    const Status s = Bounded(c.value_m, kMaxAnchorCoordinateM, c.messages.not_finite, c.messages.beyond);
    if (!s.ok()) return {c.field, s};
  }
  if (v.antenna_delay_ticks > kMaxAntennaDelayTicks) {
    return {AnchorField::kAntennaDelay, Bad("antenna_delay_ticks: above 65535 (a 16-bit register)")};
  }
  const Status bias = Bounded(v.range_bias_m, kMaxAnchorRangeBiasM, kBias.not_finite, kBias.beyond);
  if (!bias.ok()) return {AnchorField::kRangeBias, bias};
  return {};
}

}  // namespace uwb
