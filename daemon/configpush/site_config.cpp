#include "daemon/configpush/site_config.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace uwb {
namespace {

const char* MethodName(TdmaMethod m) {
  switch (m) {
    case TdmaMethod::kOneToManyDsTwr: return "one-to-many";
    case TdmaMethod::kDsTwr: return "ds-twr";
    case TdmaMethod::kSsTwr: return "ss-twr";
  }
  return "one-to-many";
}

v1::RangingMethod ProtoMethod(TdmaMethod m) {
  switch (m) {
    case TdmaMethod::kOneToManyDsTwr: return v1::RANGING_METHOD_ONE_TO_MANY_DS_TWR;
    case TdmaMethod::kDsTwr: return v1::RANGING_METHOD_DS_TWR;
    case TdmaMethod::kSsTwr: return v1::RANGING_METHOD_SS_TWR;
  }
  return v1::RANGING_METHOD_ONE_TO_MANY_DS_TWR;
}

uint32_t SfdSymbols(v1::SfdType t) { return t == v1::SFD_TYPE_DW_16 ? 16 : 8; }

}  // namespace

std::string SiteSettingsToJson(const SiteSettings& s) {
  nlohmann::json j;
  j["method"] = MethodName(s.method);
  j["rate_hz"] = s.rate_hz;
  j["report_rate_hz"] = s.report_rate_hz;
  j["min_slot_us"] = s.min_slot_us;
  j["phy"] = {{"channel", s.phy.channel},
              {"preamble_length", s.phy.preamble_length},
              {"prf_mhz", s.phy.prf_64 ? 64 : 16},
              {"data_rate", s.phy.data_rate_6m8 ? "6m8" : "850k"},
              {"preamble_code", s.phy.preamble_code}};
  j["scheduling"] = {{"per_tag", s.scheduling.per_tag},
                     {"max_anchors", s.scheduling.max_anchors},
                     {"still_hz", s.scheduling.still_hz},
                     {"floor_hz", s.scheduling.floor_hz},
                     {"capture", s.scheduling.capture},
                     {"motion_margin_m", s.scheduling.motion_margin_m},
                     {"path_loss_exponent", s.scheduling.path_loss_exponent}};
  j["filter"] = {{"mode", s.filter.mode == FilterMode::kFixedHeight ? "fixed_height" : "3d"},
                 {"fixed_height_m", s.filter.fixed_height_m},
                 {"accel_noise_mps2", s.filter.accel_noise_mps2},
                 {"range_sigma_m", s.filter.range_sigma_m},
                 {"gate_sigma", s.filter.gate_sigma},
                 {"nlos_inflate_db", s.filter.nlos_inflate_db},
                 {"nlos_reject_db", s.filter.nlos_reject_db}};
  return j.dump();
}

Status SiteSettingsFromJson(const std::string& json, SiteSettings* out) {
  const nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return Status(StatusCode::kInvalidArgument, "site settings: not a JSON object");
  }
  SiteSettings s = *out;
  try {
    if (j.contains("method")) {
      const std::string m = j["method"].get<std::string>();
      if (m == "one-to-many") s.method = TdmaMethod::kOneToManyDsTwr;
      else if (m == "ds-twr") s.method = TdmaMethod::kDsTwr;
      else if (m == "ss-twr") s.method = TdmaMethod::kSsTwr;
      else {
        return Status(StatusCode::kInvalidArgument, "method: must be one-to-many, ds-twr or ss-twr");
      }
    }
    if (j.contains("rate_hz")) s.rate_hz = j["rate_hz"].get<double>();
    if (j.contains("report_rate_hz")) s.report_rate_hz = j["report_rate_hz"].get<float>();
    if (j.contains("min_slot_us")) s.min_slot_us = j["min_slot_us"].get<uint32_t>();
    if (!(s.rate_hz > 0.1 && s.rate_hz <= 1000)) {
      return Status(StatusCode::kInvalidArgument, "rate_hz: must be in (0.1, 1000]");
    }
    if (j.contains("phy")) {
      const auto& p = j["phy"];
      if (p.contains("channel")) s.phy.channel = p["channel"].get<uint32_t>();
      if (p.contains("preamble_length")) s.phy.preamble_length = p["preamble_length"].get<uint32_t>();
      if (p.contains("prf_mhz")) s.phy.prf_64 = p["prf_mhz"].get<int>() == 64;
      if (p.contains("data_rate")) s.phy.data_rate_6m8 = p["data_rate"].get<std::string>() == "6m8";
      if (p.contains("preamble_code")) s.phy.preamble_code = p["preamble_code"].get<uint32_t>();
    }
    if (j.contains("filter")) {
      const auto& f = j["filter"];
      if (f.contains("mode")) {
        s.filter.mode = f["mode"].get<std::string>() == "fixed_height" ? FilterMode::kFixedHeight : FilterMode::k3D;
      }
      auto num = [&](const char* key, Scalar* v) {
        if (f.contains(key)) *v = static_cast<Scalar>(f[key].get<double>());
      };
      num("fixed_height_m", &s.filter.fixed_height_m);
      num("accel_noise_mps2", &s.filter.accel_noise_mps2);
      num("range_sigma_m", &s.filter.range_sigma_m);
      num("gate_sigma", &s.filter.gate_sigma);
      num("nlos_inflate_db", &s.filter.nlos_inflate_db);
      num("nlos_reject_db", &s.filter.nlos_reject_db);
    }
    if (j.contains("scheduling")) {
      const auto& g = j["scheduling"];
      if (!g.is_object()) return Status(StatusCode::kInvalidArgument, "scheduling: not a JSON object");
      SchedulingSettings& c = s.scheduling;
      if (g.contains("per_tag")) c.per_tag = g["per_tag"].get<bool>();
      if (g.contains("max_anchors")) c.max_anchors = g["max_anchors"].get<uint32_t>();
      if (g.contains("still_hz")) c.still_hz = g["still_hz"].get<double>();
      if (g.contains("floor_hz")) c.floor_hz = g["floor_hz"].get<double>();
      if (g.contains("capture")) c.capture = g["capture"].get<bool>();
      if (g.contains("motion_margin_m")) c.motion_margin_m = g["motion_margin_m"].get<double>();
      if (g.contains("path_loss_exponent")) c.path_loss_exponent = g["path_loss_exponent"].get<double>();
      if (c.max_anchors < 3 || c.max_anchors > 8)
        return Status(StatusCode::kInvalidArgument, "scheduling.max_anchors: must be 3..8, got " + std::to_string(c.max_anchors));
      if (!(c.still_hz >= 0.1 && c.still_hz <= s.rate_hz))
        return Status(StatusCode::kInvalidArgument, "scheduling.still_hz: must be in [0.1, rate_hz]");
      if (!(c.floor_hz >= 0.1 && c.floor_hz <= c.still_hz))
        return Status(StatusCode::kInvalidArgument, "scheduling.floor_hz: must be in [0.1, still_hz]");
      if (!(c.motion_margin_m >= 0 && c.motion_margin_m <= 50))
        return Status(StatusCode::kInvalidArgument, "scheduling.motion_margin_m: must be in [0, 50]");
      if (!(c.path_loss_exponent >= 1.0 && c.path_loss_exponent <= 4.0))
        return Status(StatusCode::kInvalidArgument, "scheduling.path_loss_exponent: must be in [1, 4]");
    }
  } catch (const nlohmann::json::exception& e) {
    return Status(StatusCode::kInvalidArgument, std::string("site settings: ") + e.what());
  }
  const Status fs = s.filter.Validate();
  if (!fs.ok()) {
    return Status(StatusCode::kInvalidArgument, std::string("filter: ") + fs.message());
  }
  *out = s;
  return Status::Ok();
}

v1::ConfigPush BuildSiteConfig(const SiteSettings& s, std::span<const ConfigAnchor> anchors, uint32_t tag_count,
                               const SiteBounds& bounds, TdmaPlan* plan_out, SchedulerFrame* frame_out) {
  v1::ConfigPush push;
  const size_t n = std::min(anchors.size(), kMaxPushAnchors);
  for (size_t i = 0; i < n; ++i) {
    const ConfigAnchor& a = anchors[i];
    v1::AnchorConfig* c = push.add_anchors();
    c->set_id(a.short_address);
    c->set_x_m(float(a.x_m));
    c->set_y_m(float(a.y_m));
    c->set_z_m(float(a.z_m));
    c->set_antenna_delay_ticks(a.antenna_delay_ticks);
    c->set_range_bias_m(a.range_bias_m);
  }
  TdmaInput in;
  in.method = s.method;
  in.phy = TdmaPhy{s.phy.preamble_length, SfdSymbols(s.phy.sfd), s.phy.prf_64, s.phy.data_rate_6m8};
  in.anchor_count = static_cast<uint32_t>(n);
  in.tag_count = tag_count;
  in.target_rate_hz = s.rate_hz;
  in.min_slot_us = s.min_slot_us;
  const TdmaPlan plan = PlanTdma(in);
  if (plan_out != nullptr) *plan_out = plan;
  v1::RangingSchedule* sch = push.mutable_schedule();
  sch->set_method(ProtoMethod(s.method));
  sch->set_superframe_period_us(plan.superframe_period_us);
  sch->set_slot_count(plan.slot_count);
  sch->set_slot_length_us(plan.slot_length_us);
  sch->set_report_rate_hz(s.report_rate_hz);
  if (s.scheduling.per_tag) {
    // Slots for one exchange with a tag's set; the discovery slot for one with the table (<= 12).
    TdmaInput one = in;
    one.tag_count = 1;
    one.anchor_count = s.scheduling.max_anchors;
    const uint32_t slot = PlanTdma(one).slot_length_us;
    one.anchor_count = std::clamp<uint32_t>(static_cast<uint32_t>(n), 1, 12);
    const uint32_t discovery = PlanTdma(one).slot_length_us;
    SchedulerFrame f;
    f.method = ProtoMethod(s.method);
    f.superframe_period_us = static_cast<uint32_t>(std::lround(1e6 / s.rate_hz));
    f.slot_length_us = slot;
    f.slot_count = std::max<uint32_t>(1, f.superframe_period_us / slot);
    f.reserved_slots = std::min(f.slot_count, (discovery + slot - 1) / slot);
    f.report_rate_hz = s.report_rate_hz;
    f.max_anchors = s.scheduling.max_anchors;
    f.moving_hz = s.rate_hz;
    f.still_hz = s.scheduling.still_hz;
    f.floor_hz = s.scheduling.floor_hz;
    f.motion_margin_m = s.scheduling.motion_margin_m;
    sch->set_superframe_period_us(f.superframe_period_us);
    sch->set_slot_length_us(f.reserved_slots * slot);
    sch->set_slot_count(std::max<uint32_t>(1, f.superframe_period_us / (f.reserved_slots * slot)));
    sch->set_frame_divider(std::clamp<uint32_t>(tag_count, 1, 100));
    f.discovery_offsets = sch->frame_divider();
    if (frame_out != nullptr) *frame_out = f;
  }
  v1::PhySettings* phy = push.mutable_phy();
  phy->set_channel(s.phy.channel);
  phy->set_preamble_length(s.phy.preamble_length);
  phy->set_prf(s.phy.prf_64 ? v1::PRF_64M : v1::PRF_16M);
  phy->set_data_rate(s.phy.data_rate_6m8 ? v1::DATA_RATE_6M8 : v1::DATA_RATE_850K);
  phy->set_preamble_code(s.phy.preamble_code);
  phy->set_sfd(s.phy.sfd);
  const FilterSettings& f = s.filter;
  v1::FilterSettings* pf = push.mutable_filter();
  pf->set_mode(f.mode == FilterMode::kFixedHeight ? v1::FILTER_MODE_FIXED_HEIGHT : v1::FILTER_MODE_3D);
  pf->set_fixed_height_m(float(f.fixed_height_m));
  pf->set_accel_noise_mps2(float(f.accel_noise_mps2));
  pf->set_range_sigma_m(float(f.range_sigma_m));
  pf->set_gate_sigma(float(f.gate_sigma));
  pf->set_gate_recovery_s(float(f.gate_recovery_s));
  pf->set_nlos_inflate_db(float(f.nlos_inflate_db));
  pf->set_nlos_reject_db(float(f.nlos_reject_db));
  pf->set_nlos_max_inflation(float(f.nlos_max_inflation));
  pf->set_use_anchor_bias(f.use_anchor_bias);
  pf->set_min_range_m(float(f.min_range_m));
  pf->set_max_range_m(float(f.max_range_m));
  pf->set_init_window_s(float(f.init_window_s));
  pf->set_init_max_rms_m(float(f.init_max_rms_m));
  pf->set_init_velocity_sigma_mps(float(f.init_velocity_sigma_mps));
  pf->set_coast_velocity_decay_s(float(f.coast_velocity_decay_s));
  pf->set_coast_flag_s(float(f.coast_flag_s));
  if (!bounds.empty()) {
    v1::SiteBoundsConfig* b = push.mutable_bounds();
    for (size_t i = 0; i < bounds.vertex_count && i < kMaxBoundsVertices; ++i) {
      v1::FloorVertex* v = b->add_floor();
      v->set_x_m(float(bounds.vertices[i].x()));
      v->set_y_m(float(bounds.vertices[i].y()));
    }
    if (bounds.has_height) {
      b->set_z_min_m(float(bounds.z_min_m));
      b->set_z_max_m(float(bounds.z_max_m));
    }
  }
  return push;
}

v1::ConfigPush ForDevice(const v1::ConfigPush& site, uint32_t revision, uint32_t slot_index) {
  v1::ConfigPush p = site;
  p.set_revision(revision);
  v1::RangingSchedule* sch = p.mutable_schedule();
  if (sch->frame_divider() > 0) {  // discovery layout (per-tag scheduling)
    sch->set_slot_index(0);
    sch->set_frame_offset(slot_index % sch->frame_divider());
    return p;
  }
  sch->set_slot_index(slot_index < sch->slot_count() ? slot_index : 0);
  return p;
}

}  // namespace uwb
