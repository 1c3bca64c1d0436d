#include "daemon/core/tag_calibration_record.h"

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace uwb {
namespace {

using Json = nlohmann::json;

// A number as stored (NaN is written as null by nlohmann: read back as 0).
double Num(const Json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : 0.0;
}
template <typename T>
T Int(const Json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<T>() : T{0};
}
std::string Str(const Json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

bool StateFromName(const std::string& s, TagCalibrationState* out) {
  for (TagCalibrationState st : {TagCalibrationState::kCollecting, TagCalibrationState::kDone, TagCalibrationState::kFailed}) {
    if (s == TagCalibrationStateName(st)) {
      *out = st;
      return true;
    }
  }
  return false;
}

Json ResultJson(const calibration::TagDelayResult& r) {
  Json anchors = Json::array();
  for (const calibration::TagAnchorResidual& a : r.anchors) {
    anchors.push_back(Json{{"anchor", a.anchor}, {"samples", a.samples}, {"distance_m", a.distance_m},
                           {"measured_m", a.measured_m}, {"residual_m", a.residual_m}, {"sigma_m", a.sigma_m},
                           {"weight", a.weight}});
  }
  return Json{{"delay_error_ticks", r.delay_error_ticks},
              {"sigma_ticks", r.sigma_ticks},
              {"current_register_ticks", r.current_register_ticks},
              {"proposed_register_ticks", r.proposed_register_ticks},
              {"ranges", r.ranges},
              {"skipped_ranges", r.skipped_ranges},
              {"anchors", std::move(anchors)},
              {"chi2", r.chi2},
              {"dof", r.dof},
              {"chi2_limit", r.chi2_limit},
              {"inconsistent", r.inconsistent},
              {"note", r.note},
              {"problems", r.problems}};
}

calibration::TagDelayResult ReadResult(const Json& j, uint64_t tag) {
  calibration::TagDelayResult r;
  r.tag = tag;
  r.delay_error_ticks = Num(j, "delay_error_ticks");
  r.sigma_ticks = Num(j, "sigma_ticks");
  r.current_register_ticks = Int<uint16_t>(j, "current_register_ticks");
  r.proposed_register_ticks = Int<uint16_t>(j, "proposed_register_ticks");
  r.ranges = Int<int>(j, "ranges");
  r.skipped_ranges = Int<int>(j, "skipped_ranges");
  if (auto it = j.find("anchors"); it != j.end() && it->is_array()) {
    for (const Json& a : *it) {
      calibration::TagAnchorResidual x;
      x.anchor = Int<uint64_t>(a, "anchor");
      x.samples = Int<int>(a, "samples");
      x.distance_m = Num(a, "distance_m");
      x.measured_m = Num(a, "measured_m");
      x.residual_m = Num(a, "residual_m");
      x.sigma_m = Num(a, "sigma_m");
      x.weight = Num(a, "weight");
      r.anchors.push_back(x);
    }
  }
  r.chi2 = Num(j, "chi2");
  r.dof = Int<int>(j, "dof");
  r.chi2_limit = Num(j, "chi2_limit");
  r.inconsistent = j.value("inconsistent", false);
  r.note = Str(j, "note");
  if (auto it = j.find("problems"); it != j.end() && it->is_array()) {
    for (const Json& p : *it)
      if (p.is_string()) r.problems.push_back(p.get<std::string>());
  }
  return r;
}

}  // namespace

TagCalibrationRecord ToRecord(const TagCalibration& t, int64_t now_mono_ns) {
  TagCalibrationRecord r;
  r.calibration_id = t.id();
  r.device_id = t.request().tag;
  r.who = t.request().who;
  r.x_m = t.request().point_m.x();
  r.y_m = t.request().point_m.y();
  r.z_m = t.request().point_m.z();
  r.duration_s = t.request().duration_s;
  r.started_at_ms = t.started_at_ms();
  if (t.finished()) r.finished_at_ms = t.finished_at_ms();
  r.state = TagCalibrationStateName(t.state());
  r.message = t.message();
  r.current_delay_ticks = t.current_register_ticks();
  r.accepted = t.accepted();
  r.settings_sequence = t.settings_sequence();
  Json anchors = Json::array();
  for (const TagCalibrationAnchor& a : t.anchors()) {
    anchors.push_back(Json{{"anchor_id", a.anchor_id}, {"device_id", a.device_id}, {"short_address", a.short_address},
                           {"position_m", Json::array({a.position_m.x(), a.position_m.y(), a.position_m.z()})}});
  }
  Json j{{"anchors", std::move(anchors)},
         {"ranges", t.ranges()},
         {"anchors_heard", t.anchors_heard()},
         {"ignored", t.ignored_measurements()},
         {"elapsed_s", t.elapsed_s(now_mono_ns)}};
  if (const calibration::TagDelayResult* res = t.result()) j["result"] = ResultJson(*res);
  r.result_json = j.dump(-1, ' ', false, Json::error_handler_t::replace);
  return r;
}

Result<std::unique_ptr<TagCalibration>> FromRecord(const TagCalibrationRecord& record) {
  const std::string what = "stored tag calibration " + std::to_string(record.calibration_id) + ": ";
  TagCalibrationState state;
  if (!StateFromName(record.state, &state)) return Status(StatusCode::kDataLoss, what + "unknown state \"" + record.state + "\"");
  const Json body = Json::parse(record.result_json, nullptr, false);
  if (!body.is_object() || !body.contains("anchors") || !body["anchors"].is_array()) {
    return Status(StatusCode::kDataLoss, what + "result_json has no anchors");
  }
  std::vector<TagCalibrationAnchor> anchors;
  for (const Json& a : body["anchors"]) {
    TagCalibrationAnchor x;
    x.anchor_id = Str(a, "anchor_id");
    x.device_id = Int<uint64_t>(a, "device_id");
    x.short_address = Int<uint16_t>(a, "short_address");
    if (auto it = a.find("position_m"); it != a.end() && it->is_array() && it->size() == 3) {
      for (int k = 0; k < 3; ++k) x.position_m[k] = (*it)[size_t(k)].is_number() ? (*it)[size_t(k)].get<double>() : 0.0;
    }
    anchors.push_back(std::move(x));
  }
  TagCalibrationRequest req;
  req.tag = record.device_id;
  req.point_m = Eigen::Vector3d(record.x_m, record.y_m, record.z_m);
  req.duration_s = record.duration_s;
  req.who = record.who;
  auto t = std::make_unique<TagCalibration>(record.calibration_id, std::move(req), record.current_delay_ticks,
                                            std::move(anchors), 0);
  t->set_started_at_ms(record.started_at_ms);
  t->set_finished_at_ms(record.finished_at_ms.value_or(0));
  TagCalibration::Stored st;
  st.state = state;
  st.message = record.message;
  st.ranges = Int<size_t>(body, "ranges");
  st.anchors_heard = Int<size_t>(body, "anchors_heard");
  st.ignored = Int<uint64_t>(body, "ignored");
  st.elapsed_s = Num(body, "elapsed_s");
  st.accepted = record.accepted;
  st.settings_sequence = record.settings_sequence;
  if (state == TagCalibrationState::kDone) {
    const auto it = body.find("result");
    if (it == body.end() || !it->is_object()) return Status(StatusCode::kDataLoss, what + "done but result_json has no result");
    st.result = ReadResult(*it, record.device_id);
  } else if (state == TagCalibrationState::kCollecting) {
    // Stored while it was collecting: uwbd stopped during it (the ranges are not stored).
    st.state = TagCalibrationState::kFailed;
    st.message = kRestartedDuringTagCalibration;
  }
  t->Restore(std::move(st));
  return t;
}

}  // namespace uwb
