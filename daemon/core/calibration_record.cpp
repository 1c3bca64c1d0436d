#include "daemon/core/calibration_record.h"

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace uwb {
namespace {

using Json = nlohmann::json;

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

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
bool Bool(const Json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_boolean() && it->get<bool>();
}
std::string Str(const Json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}
Eigen::Vector3d ReadVec(const Json& j, const char* key) {
  auto it = j.find(key);
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  if (it == j.end() || !it->is_array() || it->size() != 3) return v;
  for (int i = 0; i < 3; ++i) v[i] = (*it)[size_t(i)].is_number() ? (*it)[size_t(i)].get<double>() : 0.0;
  return v;
}

Json OptionsJson(const CalibrationOptions& o) {
  return Json{{"rounds", o.rounds},      {"anchors", o.anchors},   {"delays", o.delays},
              {"self_survey", o.self_survey}, {"origin", o.origin}, {"plus_x", o.plus_x},
              {"plus_y", o.plus_y},      {"three_d", o.three_d},   {"align_to_survey", o.align_to_survey},
              {"timeout_s", o.timeout_s}, {"who", o.who}};
}

CalibrationOptions ReadOptions(const Json& j) {
  CalibrationOptions o;
  o.rounds = Int<uint32_t>(j, "rounds");
  if (auto it = j.find("anchors"); it != j.end() && it->is_array()) {
    for (const Json& a : *it)
      if (a.is_string()) o.anchors.push_back(a.get<std::string>());
  }
  o.delays = Bool(j, "delays");
  o.self_survey = Bool(j, "self_survey");
  o.origin = Str(j, "origin");
  o.plus_x = Str(j, "plus_x");
  o.plus_y = Str(j, "plus_y");
  o.three_d = Bool(j, "three_d");
  o.align_to_survey = Bool(j, "align_to_survey");
  o.timeout_s = Num(j, "timeout_s");
  o.who = Str(j, "who");
  return o;
}

Json AnchorJson(const RunAnchor& a) {
  return Json{{"anchor_id", a.anchor_id},         {"device_id", a.device_id},
              {"short_address", a.short_address}, {"position_m", Vec(a.position_m)},
              {"antenna_delay_ticks", a.antenna_delay_ticks}, {"initiator", a.initiator}};
}

RunAnchor ReadAnchor(const Json& j) {
  RunAnchor a;
  a.anchor_id = Str(j, "anchor_id");
  a.device_id = Int<uint64_t>(j, "device_id");
  a.short_address = Int<uint16_t>(j, "short_address");
  a.position_m = ReadVec(j, "position_m");
  a.antenna_delay_ticks = Int<uint16_t>(j, "antenna_delay_ticks");
  a.initiator = Bool(j, "initiator");
  return a;
}

Json ProgressJson(const CalibrationProgress& p) {
  const CalibrationPlanInfo& i = p.plan;
  return Json{{"config_revision", p.config_revision},
              {"pairs_heard", p.pairs_heard},
              {"pairs_expected", p.pairs_expected},
              {"slots_done_min", p.slots_done_min},
              {"slots_per_initiator", p.slots_per_initiator},
              {"samples", p.samples},
              {"ignored_measurements", p.ignored_measurements},
              {"elapsed_s", p.elapsed_s},
              {"ranging_s", p.ranging_s},
              {"message", p.message},
              {"plan",
               {{"superframe_period_us", i.superframe_period_us},
                {"original_superframe_us", i.original_superframe_us},
                {"first_slot_start_us", i.first_slot_start_us},
                {"slot_length_us", i.slot_length_us},
                {"initiators", i.initiators},
                {"peers_per_slot", i.peers_per_slot},
                {"slots_per_initiator", i.slots_per_initiator},
                {"ranging_s", i.ranging_s},
                {"tag_slots", i.tag_slots},
                {"tag_slots_normal", i.tag_slots_normal}}}};
}

CalibrationProgress ReadProgress(const Json& j) {
  CalibrationProgress p;
  p.config_revision = Int<int64_t>(j, "config_revision");
  p.pairs_heard = Int<uint32_t>(j, "pairs_heard");
  p.pairs_expected = Int<uint32_t>(j, "pairs_expected");
  p.slots_done_min = Int<uint32_t>(j, "slots_done_min");
  p.slots_per_initiator = Int<uint32_t>(j, "slots_per_initiator");
  p.samples = Int<uint64_t>(j, "samples");
  p.ignored_measurements = Int<uint64_t>(j, "ignored_measurements");
  p.elapsed_s = Num(j, "elapsed_s");
  p.ranging_s = Num(j, "ranging_s");
  p.message = Str(j, "message");
  if (auto it = j.find("plan"); it != j.end() && it->is_object()) {
    const Json& q = *it;
    p.plan.superframe_period_us = Int<uint32_t>(q, "superframe_period_us");
    p.plan.original_superframe_us = Int<uint32_t>(q, "original_superframe_us");
    p.plan.first_slot_start_us = Int<uint32_t>(q, "first_slot_start_us");
    p.plan.slot_length_us = Int<uint32_t>(q, "slot_length_us");
    p.plan.initiators = Int<uint32_t>(q, "initiators");
    p.plan.peers_per_slot = Int<uint32_t>(q, "peers_per_slot");
    p.plan.slots_per_initiator = Int<uint32_t>(q, "slots_per_initiator");
    p.plan.ranging_s = Num(q, "ranging_s");
    p.plan.tag_slots = Int<uint32_t>(q, "tag_slots");
    p.plan.tag_slots_normal = Int<uint32_t>(q, "tag_slots_normal");
  }
  return p;
}

Json ResultAnchorJson(const CalibrationAnchorResult& a) {
  Json j{{"current", AnchorJson(a.current)},
         {"delay_estimated", a.delay_estimated},
         {"delay_error_ticks", a.delay_error_ticks},
         {"delay_sigma_ticks", a.delay_sigma_ticks},
         {"proposed_delay_ticks", a.proposed_delay_ticks},
         {"position_estimated", a.position_estimated},
         {"proposed_position_m", Vec(a.proposed_position_m)},
         {"position_sigma_m", Vec(a.position_sigma_m)},
         {"position_cov_xy_m2", a.position_cov_xy_m2},
         {"pairs", a.pairs},
         {"rejected_pairs", a.rejected_pairs},
         {"residual_rms_m", a.residual_rms_m},
         {"max_abs_residual_m", a.max_abs_residual_m},
         {"flags", a.flags},
         {"flag_names", a.flag_names},
         {"note", a.note},
         {"acceptable", a.acceptable},
         {"accepted", a.accepted}};
  if (a.suspected_displacement_m) j["suspected_displacement_m"] = Vec(*a.suspected_displacement_m);
  return j;
}

CalibrationAnchorResult ReadResultAnchor(const Json& j) {
  CalibrationAnchorResult a;
  if (auto it = j.find("current"); it != j.end() && it->is_object()) a.current = ReadAnchor(*it);
  a.delay_estimated = Bool(j, "delay_estimated");
  a.delay_error_ticks = Num(j, "delay_error_ticks");
  a.delay_sigma_ticks = Num(j, "delay_sigma_ticks");
  a.proposed_delay_ticks = Int<uint16_t>(j, "proposed_delay_ticks");
  a.position_estimated = Bool(j, "position_estimated");
  a.proposed_position_m = ReadVec(j, "proposed_position_m");
  a.position_sigma_m = ReadVec(j, "position_sigma_m");
  a.position_cov_xy_m2 = Num(j, "position_cov_xy_m2");
  if (j.contains("suspected_displacement_m")) a.suspected_displacement_m = ReadVec(j, "suspected_displacement_m");
  a.pairs = Int<int>(j, "pairs");
  a.rejected_pairs = Int<int>(j, "rejected_pairs");
  a.residual_rms_m = Num(j, "residual_rms_m");
  a.max_abs_residual_m = Num(j, "max_abs_residual_m");
  a.flags = Int<uint32_t>(j, "flags");
  a.flag_names = Str(j, "flag_names");
  a.note = Str(j, "note");
  a.acceptable = Bool(j, "acceptable");
  a.accepted = Bool(j, "accepted");
  return a;
}

bool StateFromName(const std::string& s, CalibrationState* out) {
  for (CalibrationState c : {CalibrationState::kPlanned, CalibrationState::kPushing, CalibrationState::kCollecting,
                             CalibrationState::kSolving, CalibrationState::kDone, CalibrationState::kFailed}) {
    if (s == CalibrationStateName(c)) {
      *out = c;
      return true;
    }
  }
  return false;
}

}  // namespace

CalibrationRunRecord ToRecord(CalibrationRun& run, int64_t now_mono_ns, int64_t now_wall_ms) {
  if (run.finished() && run.finished_wall_ms() == 0) run.set_finished_wall_ms(now_wall_ms);
  CalibrationRunRecord r;
  r.run_id = run.run_id();
  r.who = run.options().who;
  r.options_json = OptionsJson(run.options()).dump();
  r.started_at_ms = run.started_wall_ms();
  if (run.finished()) r.finished_at_ms = run.finished_wall_ms();
  r.state = CalibrationStateName(run.state());
  const CalibrationResult& res = run.result();
  const CalibrationProgress p = run.finished() ? res.progress : run.Progress(now_mono_ns);
  r.message = p.message;
  Json anchors = Json::array();
  for (const RunAnchor& a : run.anchors()) anchors.push_back(AnchorJson(a));
  Json j{{"anchors", std::move(anchors)}, {"progress", ProgressJson(p)}};
  if (run.state() == CalibrationState::kDone) {
    Json results = Json::array();
    for (const CalibrationAnchorResult& a : res.anchors) {
      results.push_back(ResultAnchorJson(a));
      if (a.accepted) r.accepted.push_back(a.current.anchor_id);
    }
    j["result"] = Json{{"complete", res.complete}, {"anchors", std::move(results)}, {"problems", res.problems},
                       {"reduced_chi2", res.reduced_chi2}, {"frame", res.frame}};
  }
  r.accepted_revision = res.accepted_revision;
  r.result_json = j.dump(-1, ' ', false, Json::error_handler_t::replace);
  return r;
}

Result<std::unique_ptr<CalibrationRun>> FromRecord(const CalibrationRunRecord& record) {
  const std::string what = "stored calibration run " + std::to_string(record.run_id) + ": ";
  CalibrationState state;
  if (!StateFromName(record.state, &state)) return Status(StatusCode::kDataLoss, what + "unknown state \"" + record.state + "\"");
  const Json options = Json::parse(record.options_json, nullptr, false);
  if (!options.is_object()) return Status(StatusCode::kDataLoss, what + "options_json is not a JSON object");
  const Json body = Json::parse(record.result_json, nullptr, false);
  if (!body.is_object() || !body.contains("anchors") || !body["anchors"].is_array()) {
    return Status(StatusCode::kDataLoss, what + "result_json has no anchors");
  }
  std::vector<RunAnchor> anchors;
  for (const Json& a : body["anchors"]) anchors.push_back(ReadAnchor(a));
  auto run = std::make_unique<CalibrationRun>(record.run_id, ReadOptions(options), std::move(anchors), 0);
  run->set_started_wall_ms(record.started_at_ms);
  run->set_finished_wall_ms(record.finished_at_ms.value_or(0));
  CalibrationResult res;
  res.progress = ReadProgress(body.value("progress", Json::object()));
  res.progress.run_id = record.run_id;
  res.progress.message = record.message;
  res.accepted_revision = record.accepted_revision;
  if (state == CalibrationState::kDone) {
    const Json result = body.value("result", Json::object());
    if (!result.contains("anchors") || !result["anchors"].is_array()) {
      return Status(StatusCode::kDataLoss, what + "done but result_json has no result");
    }
    res.complete = Bool(result, "complete");
    for (const Json& a : result["anchors"]) res.anchors.push_back(ReadResultAnchor(a));
    if (auto it = result.find("problems"); it != result.end() && it->is_array()) {
      for (const Json& p : *it)
        if (p.is_string()) res.problems.push_back(p.get<std::string>());
    }
    res.reduced_chi2 = Num(result, "reduced_chi2");
    res.frame = Str(result, "frame");
  } else if (state != CalibrationState::kFailed) {
    // Stored while it was going: uwbd stopped during the run.
    state = CalibrationState::kFailed;
    res.progress.message = kRestartedDuringRunMessage;
  }
  run->Restore(state, std::move(res));
  return run;
}

}  // namespace uwb
