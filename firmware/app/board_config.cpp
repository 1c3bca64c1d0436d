#include "firmware/app/board_config.h"

#include <cmath>

#include <pb_decode.h>
#include <pb_encode.h>

#include "core/geometry/anchor_limits.h"
#include "firmware/app/npb_enum.h"

namespace uwb {
namespace {

// `detail` is static (a literal or a core message).
Status Invalid(const char* detail) { return Status(StatusCode::kInvalidArgument, detail); }

bool ValidPreambleLength(uint32_t n) {
  switch (n) {
    case 32: case 64: case 128: case 256: case 512: case 1024: case 1536: case 2048: case 4096:
      return true;
    default:
      return false;
  }
}

Status ApplyPhy(const uwb_v1_PhySettings& p, hal::PhyConfig* phy) {
  if (p.channel != 5 && p.channel != 9) return Invalid("phy.channel: must be 5 or 9");
  if (!ValidPreambleLength(p.preamble_length)) return Invalid("phy.preamble_length: unsupported");
  hal::PhyConfig out = *phy;
  out.channel = static_cast<uint8_t>(p.channel);
  out.preamble_length = static_cast<uint16_t>(p.preamble_length);
  switch (NpbEnumValue(p.prf)) {
    case uwb_v1_Prf_PRF_16M: out.prf = hal::Prf::k16MHz; break;
    case uwb_v1_Prf_PRF_64M: out.prf = hal::Prf::k64MHz; break;
    default: return Invalid("phy.prf: unspecified");
  }
  switch (NpbEnumValue(p.data_rate)) {
    case uwb_v1_DataRate_DATA_RATE_850K: out.data_rate = hal::DataRate::k850kbps; break;
    case uwb_v1_DataRate_DATA_RATE_6M8: out.data_rate = hal::DataRate::k6M8bps; break;
    default: return Invalid("phy.data_rate: unspecified");
  }
  switch (NpbEnumValue(p.sfd)) {
    case uwb_v1_SfdType_SFD_TYPE_IEEE_8: out.sfd = hal::SfdType::kIeee8; break;
    case uwb_v1_SfdType_SFD_TYPE_DW_8: out.sfd = hal::SfdType::kDecawave8; break;
    case uwb_v1_SfdType_SFD_TYPE_DW_16: out.sfd = hal::SfdType::kDecawave16; break;
    case uwb_v1_SfdType_SFD_TYPE_IEEE_4Z_8: out.sfd = hal::SfdType::kIeee4z8; break;
    default: return Invalid("phy.sfd: unspecified");
  }
  const bool prf64 = out.prf == hal::Prf::k64MHz;
  if ((prf64 && (p.preamble_code < 9 || p.preamble_code > 24)) ||
      (!prf64 && (p.preamble_code < 1 || p.preamble_code > 8))) {
    return Invalid("phy.preamble_code: not valid for the PRF");
  }
  out.preamble_code = static_cast<uint8_t>(p.preamble_code);
  *phy = out;
  return Status::Ok();
}

void ApplyFilter(const uwb_v1_FilterSettings& f, FilterSettings* s) {
#define UWB_APPLY(field) \
  if (f.has_##field) s->field = static_cast<decltype(s->field)>(f.field)
  if (f.has_mode) {
    s->mode = NpbEnumValue(f.mode) == uwb_v1_FilterMode_FILTER_MODE_FIXED_HEIGHT ? FilterMode::kFixedHeight
                                                                   : FilterMode::k3D;
  }
  UWB_APPLY(fixed_height_m);
  UWB_APPLY(accel_noise_mps2);
  UWB_APPLY(range_sigma_m);
  UWB_APPLY(gate_sigma);
  UWB_APPLY(gate_recovery_s);
  UWB_APPLY(nlos_inflate_db);
  UWB_APPLY(nlos_reject_db);
  UWB_APPLY(nlos_max_inflation);
  UWB_APPLY(use_anchor_bias);
  UWB_APPLY(min_range_m);
  UWB_APPLY(max_range_m);
  UWB_APPLY(init_window_s);
  UWB_APPLY(init_max_rms_m);
  UWB_APPLY(init_velocity_sigma_mps);
  UWB_APPLY(coast_velocity_decay_s);
  UWB_APPLY(coast_flag_s);
#undef UWB_APPLY
}

Status AnchorFromProto(const uwb_v1_AnchorConfig& a, AnchorEntry* out) {
  if (!CheckShortAddress(a.id).ok()) return Invalid("anchors.id: must be 1..65534");
  // The limits the gateway enforces on its side too (core/geometry/anchor_limits.h).
  const AnchorVerdict limits =
      CheckAnchorValues(AnchorValues{a.x_m, a.y_m, a.z_m, a.antenna_delay_ticks, a.range_bias_m});
  if (!limits.ok()) return Invalid(limits.status.message());
  AnchorEntry e;
  e.id = static_cast<uint16_t>(a.id);
  e.x_m = a.x_m;
  e.y_m = a.y_m;
  e.z_m = a.z_m;
  e.antenna_delay_ticks = a.antenna_delay_ticks == 0 ? 16385 : static_cast<uint16_t>(a.antenna_delay_ticks);
  e.range_bias_m = a.range_bias_m;
  *out = e;
  return Status::Ok();
}

}  // namespace

Status ScheduleFromProto(const uwb_v1_RangingSchedule& s, RangingMethod* method, TdmaSchedule* out) {
  RangingMethod m = RangingMethod::kOneToManyDsTwr;
  switch (NpbEnumValue(s.method)) {
    case uwb_v1_RangingMethod_RANGING_METHOD_UNSPECIFIED:
    case uwb_v1_RangingMethod_RANGING_METHOD_ONE_TO_MANY_DS_TWR: m = RangingMethod::kOneToManyDsTwr; break;
    case uwb_v1_RangingMethod_RANGING_METHOD_SS_TWR: m = RangingMethod::kSsTwr; break;
    case uwb_v1_RangingMethod_RANGING_METHOD_DS_TWR: m = RangingMethod::kDsTwr; break;
    default: return Invalid("schedule.method: unknown");
  }
  if (s.superframe_period_us < 1000 || s.superframe_period_us > 10'000'000) {
    return Invalid("schedule.superframe_period_us: outside 1 ms .. 10 s");
  }
  if (s.slot_count == 0) return Invalid("schedule.slot_count: must be >= 1");
  if (s.slot_index >= s.slot_count) return Invalid("schedule.slot_index: >= slot_count");
  if (s.slot_length_us < 500) return Invalid("schedule.slot_length_us: below 500 us");
  if (uint64_t{s.slot_count} * s.slot_length_us > s.superframe_period_us) {
    return Invalid("schedule.slot_length_us: slots exceed the superframe");
  }
  if (!std::isfinite(s.report_rate_hz) || s.report_rate_hz < 0 || s.report_rate_hz > 1000) {
    return Invalid("schedule.report_rate_hz: outside 0 .. 1000");
  }
  if (s.frame_divider > kMaxFrameDivider) return Invalid("schedule.frame_divider: outside 0 .. 100");
  if (s.frame_divider <= 1 ? s.frame_offset != 0 : s.frame_offset >= s.frame_divider) {
    return Invalid("schedule.frame_offset: must be < frame_divider");
  }
  TdmaSchedule t;
  t.superframe_period_us = s.superframe_period_us;
  t.slot_index = s.slot_index;
  t.slot_count = s.slot_count;
  t.slot_length_us = s.slot_length_us;
  t.report_rate_hz = s.report_rate_hz;
  t.frame_divider = s.frame_divider;
  t.frame_offset = s.frame_offset;
  *method = m;
  *out = t;
  return Status::Ok();
}

void ScheduleToProto(RangingMethod method, const TdmaSchedule& t, uwb_v1_RangingSchedule* out) {
  *out = uwb_v1_RangingSchedule_init_zero;
  switch (method) {
    case RangingMethod::kSsTwr: out->method = uwb_v1_RangingMethod_RANGING_METHOD_SS_TWR; break;
    case RangingMethod::kDsTwr: out->method = uwb_v1_RangingMethod_RANGING_METHOD_DS_TWR; break;
    case RangingMethod::kOneToManyDsTwr:
      out->method = uwb_v1_RangingMethod_RANGING_METHOD_ONE_TO_MANY_DS_TWR;
      break;
  }
  out->superframe_period_us = t.superframe_period_us;
  out->slot_index = t.slot_index;
  out->slot_count = t.slot_count;
  out->slot_length_us = t.slot_length_us;
  out->report_rate_hz = t.report_rate_hz;
  out->frame_divider = t.frame_divider;
  out->frame_offset = t.frame_offset;
}

Status BoundsFromPush(const uwb_v1_SiteBoundsConfig& in, SiteBounds* out) {
  if (in.floor_count > kMaxBoundsVertices) return Invalid("bounds.floor: more than 16 vertices");
  SiteBounds b;
  b.vertex_count = in.floor_count;
  for (size_t i = 0; i < in.floor_count; ++i) {
    if (!CheckAnchorCoordinate(in.floor[i].x_m).ok() || !CheckAnchorCoordinate(in.floor[i].y_m).ok()) {
      return Invalid("bounds.floor: a vertex is not finite or beyond 10 km");
    }
    b.vertices[i] = Vector2(Scalar(in.floor[i].x_m), Scalar(in.floor[i].y_m));
  }
  if (in.has_z_min_m != in.has_z_max_m) return Invalid("bounds: z_min_m and z_max_m go together");
  if (in.has_z_min_m) {
    if (!CheckAnchorCoordinate(in.z_min_m).ok() || !CheckAnchorCoordinate(in.z_max_m).ok()) {
      return Invalid("bounds: z_min_m/z_max_m not finite or beyond 10 km");
    }
    b.has_height = true;
    b.z_min_m = Scalar(in.z_min_m);
    b.z_max_m = Scalar(in.z_max_m);
  }
  if (const Status v = b.Validate(); !v.ok()) return Invalid(v.message());
  *out = b;
  return Status::Ok();
}

Status CalibrationFromPush(const uwb_v1_CalibrationPlan& in, const BoardConfig& config, CalibrationConfig* out) {
  if (in.run_id == 0) return Invalid("calibration.run_id: must be > 0");
  if (in.rounds < 1 || in.rounds > kMaxCalibrationRounds) return Invalid("calibration.rounds: outside 1 .. 1000");
  if (in.slot_length_us < kMinCalibrationSlotUs) return Invalid("calibration.slot_length_us: below one DS-TWR exchange");
  uint64_t bits = in.initiator_mask;
  if (in.initiator_bits.size > 0) {  // wins over initiator_mask
    if (in.initiator_bits.size > kMaxInitiatorBytes) return Invalid("calibration.initiator_bits: more than 8 bytes");
    bits = 0;
    for (size_t b = 0; b < in.initiator_bits.size; ++b) bits |= uint64_t{in.initiator_bits.bytes[b]} << (8 * b);
  }
  const bool by_bits = in.initiator_bits.size > 0;
  uint32_t initiators = 0;
  for (size_t j = 0; j < 64; ++j) {
    if ((bits >> j) & 1u) {
      if (j >= config.anchor_count) {
        return Invalid(by_bits ? "calibration.initiator_bits: names an anchor beyond the table"
                               : "calibration.initiator_mask: names an anchor beyond the table");
      }
      ++initiators;
    }
  }
  if (initiators == 0) {
    return Invalid(by_bits ? "calibration.initiator_bits: names no anchor" : "calibration.initiator_mask: names no anchor");
  }
  const uint64_t end = uint64_t{in.first_slot_start_us} + uint64_t{initiators} * in.slot_length_us;
  if (end > config.schedule.superframe_period_us) return Invalid("calibration: slots exceed the superframe");
  *out = CalibrationConfig{in.run_id, in.rounds, in.first_slot_start_us, in.slot_length_us, bits};
  return Status::Ok();
}

int CalibrationSlotOf(const BoardConfig& config, uint16_t address) {
  if (!config.calibration.active()) return -1;
  int slot = 0;
  for (size_t j = 0; j < config.anchor_count && j < 64; ++j) {
    if (((config.calibration.initiators >> j) & 1u) == 0) continue;
    if (config.anchors[j].id == address) return slot;
    ++slot;
  }
  return -1;
}

int BoardConfig::FindAnchor(uint16_t id) const {
  for (size_t i = 0; i < anchor_count; ++i) {
    if (anchors[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

uwb_v1_ConfigResult ConfigResultOf(const Status& verdict) {
  switch (verdict.code()) {
    case StatusCode::kOk: return uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED;
    case StatusCode::kInvalidArgument: return uwb_v1_ConfigResult_CONFIG_RESULT_INVALID;
    case StatusCode::kFailedPrecondition: return uwb_v1_ConfigResult_CONFIG_RESULT_STALE;
    default: return uwb_v1_ConfigResult_CONFIG_RESULT_UNSUPPORTED;
  }
}

Status CheckConfigPart(const uwb_v1_ConfigPush& part) {
  if (part.revision == 0) return Invalid("revision: must be > 0");
  if (part.part_count > kMaxConfigParts) return Invalid("part_count: more than 8");
  const uint32_t count = part.part_count == 0 ? 1 : part.part_count;
  if (part.part >= count) return Invalid("part: must be < part_count");
  if (part.anchors_count > kMaxPartAnchors) return Invalid("anchors: too many");
  if (uint64_t{part.anchors_offset} + part.anchors_count > kMaxSiteAnchors) {
    return Invalid("anchors_offset: anchors beyond the 64 of a table");
  }
  if (part.part == 0 && part.anchors_offset != 0) return Invalid("anchors_offset: must be 0 in part 0");
  if (part.part != 0 && (part.has_schedule || part.has_phy || part.has_filter || part.has_bounds || part.has_calibration)) {
    return Invalid("part: only part 0 carries schedule, phy, filter, bounds and calibration");
  }
  return Status::Ok();
}

Status ConfigFromPush(const uwb_v1_ConfigPush& push, const BoardConfig& base, BoardConfig* out) {
  if (const Status v = CheckConfigPart(push); !v.ok()) return v;
  if (push.part_count > 1) return Invalid("part_count: a part of a multi-part revision");
  return ConfigFromParts(push, std::span<const uwb_v1_AnchorConfig>(push.anchors, push.anchors_count), base, out);
}

Status ConfigFromParts(const uwb_v1_ConfigPush& push, std::span<const uwb_v1_AnchorConfig> anchors,
                       const BoardConfig& base, BoardConfig* out) {
  if (push.revision == 0) return Invalid("revision: must be > 0");
  if (anchors.size() > kMaxSiteAnchors) return Invalid("anchors: more than 64 in the table");
  BoardConfig c = base;
  c.revision = push.revision;
  c.anchor_count = static_cast<uint8_t>(anchors.size());
  for (size_t i = 0; i < anchors.size(); ++i) {
    const uwb_v1_AnchorConfig& a = anchors[i];
    if (const Status v = AnchorFromProto(a, &c.anchors[i]); !v.ok()) return v;
    for (size_t j = 0; j < i; ++j) {
      if (anchors[j].id == a.id) return Invalid("anchors.id: duplicate");
    }
  }
  if (push.has_schedule) {
    const Status v = ScheduleFromProto(push.schedule, &c.method, &c.schedule);
    if (!v.ok()) return v;
  }
  if (push.has_phy) {
    const Status v = ApplyPhy(push.phy, &c.phy);
    if (!v.ok()) return v;
  }
  if (push.has_filter) ApplyFilter(push.filter, &c.filter);
  c.bounds = SiteBounds{};
  if (push.has_bounds) {
    const Status v = BoundsFromPush(push.bounds, &c.bounds);
    if (!v.ok()) return v;
  }
  c.calibration = CalibrationConfig{};
  if (push.has_calibration) {
    const Status v = CalibrationFromPush(push.calibration, c, &c.calibration);
    if (!v.ok()) return v;
  }
  const Status fs = c.filter.Validate();
  if (!fs.ok()) {
    return Invalid(fs.message()[0] != '\0' ? fs.message() : "filter: invalid");
  }
  *out = c;
  return Status::Ok();
}

size_t ConfigPartCount(const BoardConfig& c) {
  return c.anchor_count <= kAnchorsPerPart ? 1 : (c.anchor_count + kAnchorsPerPart - 1) / kAnchorsPerPart;
}

void ConfigToPart(const BoardConfig& c, size_t part, uwb_v1_ConfigPush* out) {
  *out = uwb_v1_ConfigPush_init_zero;
  out->revision = c.revision;
  const size_t parts = ConfigPartCount(c);
  if (parts > 1) {
    out->part = static_cast<uint32_t>(part);
    out->part_count = static_cast<uint32_t>(parts);
  }
  const size_t first = part * kAnchorsPerPart;
  const size_t end = first + kAnchorsPerPart < c.anchor_count ? first + kAnchorsPerPart : c.anchor_count;
  out->anchors_offset = static_cast<uint32_t>(first);
  out->anchors_count = static_cast<pb_size_t>(end > first ? end - first : 0);
  for (size_t i = first; i < end; ++i) {
    const AnchorEntry& e = c.anchors[i];
    out->anchors[i - first] = uwb_v1_AnchorConfig{e.id, e.x_m, e.y_m, e.z_m, e.antenna_delay_ticks, e.range_bias_m};
  }
  if (part != 0) return;
  out->has_schedule = true;
  ScheduleToProto(c.method, c.schedule, &out->schedule);
  out->has_phy = true;
  out->phy.channel = c.phy.channel;
  out->phy.preamble_length = c.phy.preamble_length;
  out->phy.prf = c.phy.prf == hal::Prf::k16MHz ? uwb_v1_Prf_PRF_16M : uwb_v1_Prf_PRF_64M;
  out->phy.data_rate = c.phy.data_rate == hal::DataRate::k850kbps ? uwb_v1_DataRate_DATA_RATE_850K
                                                                  : uwb_v1_DataRate_DATA_RATE_6M8;
  out->phy.preamble_code = c.phy.preamble_code;
  switch (c.phy.sfd) {
    case hal::SfdType::kIeee8: out->phy.sfd = uwb_v1_SfdType_SFD_TYPE_IEEE_8; break;
    case hal::SfdType::kDecawave8: out->phy.sfd = uwb_v1_SfdType_SFD_TYPE_DW_8; break;
    case hal::SfdType::kDecawave16: out->phy.sfd = uwb_v1_SfdType_SFD_TYPE_DW_16; break;
    case hal::SfdType::kIeee4z8: out->phy.sfd = uwb_v1_SfdType_SFD_TYPE_IEEE_4Z_8; break;
  }
  out->has_filter = true;
  uwb_v1_FilterSettings& f = out->filter;
  const FilterSettings& s = c.filter;
#define UWB_PUT(field)   \
  f.has_##field = true; \
  f.field = static_cast<decltype(f.field)>(s.field)
  f.has_mode = true;
  f.mode = s.mode == FilterMode::kFixedHeight ? uwb_v1_FilterMode_FILTER_MODE_FIXED_HEIGHT
                                              : uwb_v1_FilterMode_FILTER_MODE_3D;
  UWB_PUT(fixed_height_m);
  UWB_PUT(accel_noise_mps2);
  UWB_PUT(range_sigma_m);
  UWB_PUT(gate_sigma);
  UWB_PUT(gate_recovery_s);
  UWB_PUT(nlos_inflate_db);
  UWB_PUT(nlos_reject_db);
  UWB_PUT(nlos_max_inflation);
  UWB_PUT(use_anchor_bias);
  UWB_PUT(min_range_m);
  UWB_PUT(max_range_m);
  UWB_PUT(init_window_s);
  UWB_PUT(init_max_rms_m);
  UWB_PUT(init_velocity_sigma_mps);
  UWB_PUT(coast_velocity_decay_s);
  UWB_PUT(coast_flag_s);
#undef UWB_PUT
  out->has_bounds = !c.bounds.empty();
  out->bounds.floor_count = static_cast<pb_size_t>(c.bounds.vertex_count);
  for (size_t i = 0; i < c.bounds.vertex_count; ++i) {
    out->bounds.floor[i].x_m = static_cast<float>(c.bounds.vertices[i].x());
    out->bounds.floor[i].y_m = static_cast<float>(c.bounds.vertices[i].y());
  }
  out->bounds.has_z_min_m = out->bounds.has_z_max_m = c.bounds.has_height;
  out->bounds.z_min_m = static_cast<float>(c.bounds.z_min_m);
  out->bounds.z_max_m = static_cast<float>(c.bounds.z_max_m);
  out->has_calibration = c.calibration.active();
  if (out->has_calibration) {
    const CalibrationConfig& k = c.calibration;
    out->calibration = uwb_v1_CalibrationPlan_init_zero;
    out->calibration.run_id = k.run_id;
    out->calibration.rounds = k.rounds;
    out->calibration.first_slot_start_us = k.first_slot_start_us;
    out->calibration.slot_length_us = k.slot_length_us;
    if (c.anchor_count <= kMaxMaskAnchors) {
      out->calibration.initiator_mask = static_cast<uint32_t>(k.initiators);
    } else {
      const size_t bytes = (c.anchor_count + 7) / 8;
      out->calibration.initiator_bits.size = static_cast<pb_size_t>(bytes);
      for (size_t b = 0; b < bytes; ++b) out->calibration.initiator_bits.bytes[b] = static_cast<uint8_t>(k.initiators >> (8 * b));
    }
  }
}

Result<size_t> EncodeConfigPush(const uwb_v1_ConfigPush& push, std::span<uint8_t> out) {
  pb_ostream_t os = pb_ostream_from_buffer(out.data(), out.size());
  if (!pb_encode(&os, uwb_v1_ConfigPush_fields, &push)) {
    return Status(StatusCode::kResourceExhausted, "config does not fit");
  }
  return os.bytes_written;
}

Status DecodeConfigPush(std::span<const uint8_t> in, uwb_v1_ConfigPush* out) {
  *out = uwb_v1_ConfigPush_init_zero;
  pb_istream_t is = pb_istream_from_buffer(in.data(), in.size());
  if (!pb_decode(&is, uwb_v1_ConfigPush_fields, out)) {
    return Status(StatusCode::kDataLoss, "config record does not decode");
  }
  return Status::Ok();
}

}  // namespace uwb
