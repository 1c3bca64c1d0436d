// CalibrationService: the calibration run of GatewayCore (issue 13) over gRPC / REST.
#include <algorithm>
#include <memory>
#include <optional>
#include <vector>

#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"
#include "daemon/core/calibration_record.h"
#include "daemon/core/calibration_run.h"
#include "daemon/core/tag_calibration.h"
#include "daemon/core/tag_calibration_record.h"

namespace uwb {

using api_util::Call;
using api_util::WaitGateway;

namespace {

api::CalibrationState StateOf(CalibrationState s) {
  switch (s) {
    case CalibrationState::kPlanned: return api::CALIBRATION_STATE_PLANNED;
    case CalibrationState::kPushing: return api::CALIBRATION_STATE_PUSHING;
    case CalibrationState::kCollecting: return api::CALIBRATION_STATE_COLLECTING;
    case CalibrationState::kSolving: return api::CALIBRATION_STATE_SOLVING;
    case CalibrationState::kDone: return api::CALIBRATION_STATE_DONE;
    case CalibrationState::kFailed: return api::CALIBRATION_STATE_FAILED;
  }
  return api::CALIBRATION_STATE_UNSPECIFIED;
}

void Fill(const CalibrationRun& run, int64_t now_ns, api::CalibrationRun* out) {
  const bool finished = run.finished();
  const CalibrationProgress p = finished ? run.result().progress : run.Progress(now_ns);
  out->set_run_id(run.run_id());
  out->set_state(StateOf(run.state()));
  out->set_config_revision(p.config_revision);
  out->set_pairs_heard(p.pairs_heard);
  out->set_pairs_expected(p.pairs_expected);
  out->set_slots_done(p.slots_done_min);
  out->set_slots_per_initiator(p.slots_per_initiator);
  out->set_samples(p.samples);
  out->set_elapsed_s(p.elapsed_s);
  out->set_ranging_s(p.ranging_s);
  out->set_message(finished ? run.result().progress.message : p.message);
  out->set_who(run.options().who);
  out->set_started_at_ms(run.started_wall_ms());
  out->set_finished_at_ms(finished ? run.finished_wall_ms() : 0);
  api::CalibrationPlan* plan = out->mutable_plan();
  plan->set_superframe_period_us(p.plan.superframe_period_us);
  plan->set_slot_length_us(p.plan.slot_length_us);
  plan->set_initiators(p.plan.initiators);
  plan->set_peers_per_slot(p.plan.peers_per_slot);
  plan->set_slots_per_initiator(p.plan.slots_per_initiator);
  plan->set_ranging_s(p.plan.ranging_s);
  plan->set_tag_slots(p.plan.tag_slots);
  plan->set_tag_slots_normal(p.plan.tag_slots_normal);
  plan->set_original_superframe_us(p.plan.original_superframe_us);
  if (run.state() != CalibrationState::kDone) return;
  const CalibrationResult& r = run.result();
  out->set_complete(r.complete);
  out->set_accepted_revision(r.accepted_revision);
  out->set_frame(r.frame);
  for (const std::string& s : r.problems) out->add_problems(s);
  for (const CalibrationAnchorResult& a : r.anchors) {
    api::CalibrationAnchor* o = out->add_anchors();
    o->set_anchor_id(a.current.anchor_id);
    o->set_device_id(a.current.device_id);
    o->set_x_m(a.current.position_m.x());
    o->set_y_m(a.current.position_m.y());
    o->set_z_m(a.current.position_m.z());
    o->set_antenna_delay_ticks(a.current.antenna_delay_ticks);
    o->set_delay_estimated(a.delay_estimated);
    o->set_delay_error_ticks(a.delay_error_ticks);
    o->set_delay_sigma_ticks(a.delay_sigma_ticks);
    o->set_proposed_delay_ticks(a.proposed_delay_ticks);
    o->set_position_estimated(a.position_estimated);
    o->set_proposed_x_m(a.proposed_position_m.x());
    o->set_proposed_y_m(a.proposed_position_m.y());
    o->set_proposed_z_m(a.proposed_position_m.z());
    o->set_sigma_x_m(a.position_sigma_m.x());
    o->set_sigma_y_m(a.position_sigma_m.y());
    o->set_sigma_z_m(a.position_sigma_m.z());
    o->set_cov_xy_m2(a.position_cov_xy_m2);
    if (a.suspected_displacement_m) {
      o->set_has_suspected_displacement(true);
      o->set_displacement_x_m(a.suspected_displacement_m->x());
      o->set_displacement_y_m(a.suspected_displacement_m->y());
      o->set_displacement_z_m(a.suspected_displacement_m->z());
    }
    o->set_pairs(a.pairs);
    o->set_rejected_pairs(a.rejected_pairs);
    o->set_residual_rms_m(a.residual_rms_m);
    o->set_max_abs_residual_m(a.max_abs_residual_m);
    for (size_t at = 0; at < a.flag_names.size();) {
      const size_t comma = a.flag_names.find(',', at);
      o->add_flags(a.flag_names.substr(at, comma == std::string::npos ? std::string::npos : comma - at));
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
    o->set_note(a.note);
    o->set_acceptable(a.acceptable);
    o->set_accepted(a.accepted);
  }
}

void FillTag(const TagCalibration& t, const DeviceRecord* tag, int64_t now_ns, api::TagCalibration* out) {
  out->set_calibration_id(t.id());
  out->set_device_id(t.request().tag);
  out->set_state(t.state() == TagCalibrationState::kCollecting ? api::TAG_CALIBRATION_STATE_COLLECTING
                 : t.state() == TagCalibrationState::kDone     ? api::TAG_CALIBRATION_STATE_DONE
                                                               : api::TAG_CALIBRATION_STATE_FAILED);
  out->set_x_m(t.request().point_m.x());
  out->set_y_m(t.request().point_m.y());
  out->set_z_m(t.request().point_m.z());
  out->set_duration_s(t.request().duration_s);
  out->set_elapsed_s(t.elapsed_s(now_ns));
  out->set_ranges(uint32_t(t.ranges()));
  out->set_anchors_heard(uint32_t(t.anchors_heard()));
  out->set_current_delay_ticks(t.current_register_ticks());
  out->set_message(t.message());
  out->set_accepted(t.accepted());
  out->set_settings_sequence(t.settings_sequence());
  out->set_acked(t.accepted() && tag != nullptr && tag->settings_acked_sequence >= t.settings_sequence());
  out->set_who(t.request().who);
  out->set_started_at_ms(t.started_at_ms());
  out->set_finished_at_ms(t.finished() ? t.finished_at_ms() : 0);
  const calibration::TagDelayResult* r = t.result();
  if (r == nullptr) return;
  out->set_delay_error_ticks(r->delay_error_ticks);
  out->set_delay_sigma_ticks(r->sigma_ticks);
  out->set_proposed_delay_ticks(r->proposed_register_ticks);
  out->set_inconsistent(r->inconsistent);
  out->set_chi2(r->chi2);
  out->set_chi2_limit(r->chi2_limit);
  for (const std::string& p : r->problems) out->add_problems(p);
  for (const calibration::TagAnchorResidual& a : r->anchors) {
    api::TagCalibrationAnchor* o = out->add_anchors();
    const TagCalibrationAnchor* known = t.AnchorByDevice(a.anchor);
    if (known != nullptr) o->set_anchor_id(known->anchor_id);
    o->set_device_id(a.anchor);
    o->set_ranges(a.samples);
    o->set_distance_m(a.distance_m);
    o->set_measured_m(a.measured_m);
    o->set_residual_m(a.residual_m);
    o->set_sigma_m(a.sigma_m);
    o->set_rejected(a.weight <= 0);
  }
}

grpc::Status NoGateway(const char* what) {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, std::string(what) + ": no gateway core runs in this process");
}

}  // namespace

grpc::Status CalibrationServiceImpl::Read(uint32_t run_id, api::CalibrationRun* out) {
  // The gateway's run (the latest, live) first; an older one from the store.
  auto found = std::make_shared<bool>(false);
  auto msg = std::make_shared<api::CalibrationRun>();
  UWB_API_RETURN_IF_ERROR(WaitGateway(
      d_,
      d_.gateway->ReadCalibration([run_id, found, msg](const CalibrationRun* run, int64_t now_ns) {
        if (run == nullptr || (run_id != 0 && run->run_id() != run_id)) return;
        *found = true;
        Fill(*run, now_ns, msg.get());
      }),
      "read calibration run", nullptr));
  if (*found) {
    *out = *msg;
    return grpc::Status::OK;
  }
  if (run_id == 0) return grpc::Status(grpc::StatusCode::NOT_FOUND, "no calibration run yet");
  auto [st, rec] = Call<Result<CalibrationRunRecord>>(d_, "read calibration run",
                                                      [run_id](Store& s) { return s.GetCalibrationRun(run_id); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!rec->ok()) return ToGrpc(rec->status());
  auto run = FromRecord(**rec);
  if (!run.ok()) return ToGrpc(run.status());
  Fill(**run, 0, out);
  return grpc::Status::OK;
}

grpc::Status CalibrationServiceImpl::ListCalibrationRuns(grpc::ServerContext* ctx,
                                                         const api::ListCalibrationRunsRequest* req,
                                                         api::ListCalibrationRunsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (req->limit() > Store::kMaxCalibrationRuns) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "limit: at most " + std::to_string(Store::kMaxCalibrationRuns) + " (the runs kept)");
  }
  const size_t limit = req->limit() == 0 ? 20 : req->limit();
  auto [st, recs] = Call<Result<std::vector<CalibrationRunRecord>>>(
      d_, "list calibration runs", [limit](Store& s) { return s.ListCalibrationRuns(limit); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!recs->ok()) return ToGrpc(recs->status());
  // The gateway's run with its live progress in place of its stored copy (or first, not stored yet).
  auto live = std::make_shared<std::optional<api::CalibrationRun>>();
  if (d_.gateway != nullptr) {
    UWB_API_RETURN_IF_ERROR(WaitGateway(
        d_,
        d_.gateway->ReadCalibration([live](const CalibrationRun* run, int64_t now_ns) {
          if (run == nullptr) return;
          live->emplace();
          Fill(*run, now_ns, &**live);
        }),
        "read calibration run", nullptr));
  }
  bool live_used = false;
  for (const CalibrationRunRecord& r : **recs) {
    if (*live && (*live)->run_id() == r.run_id) {
      *out->add_runs() = **live;
      live_used = true;
      continue;
    }
    auto run = FromRecord(r);
    if (!run.ok()) return ToGrpc(run.status());
    Fill(**run, 0, out->add_runs());
  }
  if (*live && !live_used && (out->runs().empty() || out->runs(0).started_at_ms() <= (*live)->started_at_ms())) {
    *out->mutable_runs()->Add() = **live;
    std::rotate(out->mutable_runs()->begin(), out->mutable_runs()->end() - 1, out->mutable_runs()->end());
    if (size_t(out->runs_size()) > limit) out->mutable_runs()->RemoveLast();
  }
  return grpc::Status::OK;
}

grpc::Status CalibrationServiceImpl::StartCalibration(grpc::ServerContext* ctx, const api::StartCalibrationRequest* req,
                                                      api::CalibrationRun* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (d_.gateway == nullptr) return NoGateway("start calibration");
  CalibrationOptions o;
  o.rounds = req->rounds() == 0 ? 10u : req->rounds();
  o.anchors.assign(req->anchors().begin(), req->anchors().end());
  o.delays = req->delays();
  o.self_survey = req->self_survey();
  if (!o.delays && !o.self_survey) o.delays = true;  // the default: delays
  o.origin = req->origin();
  o.plus_x = req->plus_x();
  o.plus_y = req->plus_y();
  o.three_d = req->three_d();
  o.align_to_survey = req->align_to_survey();
  if (!(req->timeout_s() >= 0)) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "timeout_s: must be >= 0");
  o.timeout_s = req->timeout_s();
  o.who = who;
  std::future<Result<ControlReply>> f = d_.gateway->StartCalibration(o);
  if (f.wait_for(d_.timeout) != std::future_status::ready) return BackendTimeout("start calibration");
  Result<ControlReply> r = f.get();
  if (!r.ok()) return ToGrpc(r.status());
  return Read(r->calibration_run, out);
}

grpc::Status CalibrationServiceImpl::GetCalibration(grpc::ServerContext* ctx, const api::GetCalibrationRequest* req,
                                                    api::CalibrationRun* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (d_.gateway == nullptr) return NoGateway("get calibration");
  return Read(req->run_id(), out);
}

grpc::Status CalibrationServiceImpl::AcceptCalibration(grpc::ServerContext* ctx, const api::AcceptCalibrationRequest* req,
                                                       api::AcceptCalibrationResponse* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (d_.gateway == nullptr) return NoGateway("accept calibration");
  if (req->run_id() == 0) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "run_id: required");
  int64_t revision = 0;
  UWB_API_RETURN_IF_ERROR(WaitGateway(
      d_, d_.gateway->AcceptCalibration(req->run_id(), {req->anchors().begin(), req->anchors().end()}, who),
      "accept calibration", &revision));
  out->set_config_revision(revision);
  api::CalibrationRun run;
  if (Read(req->run_id(), &run).ok()) {
    for (const api::CalibrationAnchor& a : run.anchors())
      if (a.accepted()) out->add_accepted(a.anchor_id());
  }
  return grpc::Status::OK;
}

grpc::Status CalibrationServiceImpl::ReadTag(uint32_t id, api::TagCalibration* out) {
  auto found = std::make_shared<bool>(false);
  auto msg = std::make_shared<api::TagCalibration>();
  UWB_API_RETURN_IF_ERROR(WaitGateway(
      d_,
      d_.gateway->ReadTagCalibration([id, found, msg](const TagCalibration* t, const DeviceRecord* tag, int64_t now_ns) {
        if (t == nullptr || (id != 0 && t->id() != id)) return;
        *found = true;
        FillTag(*t, tag, now_ns, msg.get());
      }),
      "read tag calibration", nullptr));
  if (*found) {
    *out = *msg;
    return grpc::Status::OK;
  }
  if (id == 0) return grpc::Status(grpc::StatusCode::NOT_FOUND, "no tag calibration yet");
  // An older one from the store (with its tag's record: whether the tag acked the accept).
  auto [st, rec] = Call<std::pair<Result<TagCalibrationRecord>, std::optional<DeviceRecord>>>(
      d_, "read tag calibration", [id](Store& s) {
        auto r = s.GetTagCalibration(id);
        std::optional<DeviceRecord> dev;
        if (r.ok()) {
          auto d = s.GetDevice(r->device_id);
          if (d.ok()) dev = std::move(d).value();
        }
        return std::make_pair(std::move(r), std::move(dev));
      });
  UWB_API_RETURN_IF_ERROR(st);
  if (!rec->first.ok()) return ToGrpc(rec->first.status());
  auto t = FromRecord(*rec->first);
  if (!t.ok()) return ToGrpc(t.status());
  FillTag(**t, rec->second ? &*rec->second : nullptr, 0, out);
  return grpc::Status::OK;
}

grpc::Status CalibrationServiceImpl::ListTagCalibrations(grpc::ServerContext* ctx,
                                                         const api::ListTagCalibrationsRequest* req,
                                                         api::ListTagCalibrationsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (req->limit() > Store::kMaxTagCalibrations) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "limit: at most " + std::to_string(Store::kMaxTagCalibrations) + " (the calibrations kept)");
  }
  const size_t limit = req->limit() == 0 ? 20 : req->limit();
  const uint64_t only = req->device_id();
  using Listed = std::pair<Result<std::vector<TagCalibrationRecord>>, std::vector<DeviceRecord>>;
  auto [st, got] = Call<Listed>(d_, "list tag calibrations", [](Store& s) {
    auto recs = s.ListTagCalibrations();
    std::vector<DeviceRecord> devices;
    if (recs.ok()) {
      for (const TagCalibrationRecord& r : *recs) {
        if (std::none_of(devices.begin(), devices.end(), [&](const DeviceRecord& d) { return d.device_id == r.device_id; })) {
          if (auto d = s.GetDevice(r.device_id); d.ok()) devices.push_back(std::move(d).value());
        }
      }
    }
    return Listed(std::move(recs), std::move(devices));
  });
  UWB_API_RETURN_IF_ERROR(st);
  if (!got->first.ok()) return ToGrpc(got->first.status());
  const std::vector<DeviceRecord>& devices = got->second;
  // The gateway's latest with its live state in place of its stored copy (or first, not stored yet).
  auto live = std::make_shared<std::optional<api::TagCalibration>>();
  if (d_.gateway != nullptr) {
    UWB_API_RETURN_IF_ERROR(WaitGateway(
        d_,
        d_.gateway->ReadTagCalibration([live](const TagCalibration* t, const DeviceRecord* tag, int64_t now_ns) {
          if (t == nullptr) return;
          live->emplace();
          FillTag(*t, tag, now_ns, &**live);
        }),
        "read tag calibration", nullptr));
  }
  if (*live && only != 0 && (*live)->device_id() != only) live->reset();
  bool live_used = false;
  for (const TagCalibrationRecord& r : got->first.value()) {
    if (only != 0 && r.device_id != only) continue;
    if (size_t(out->calibrations_size()) >= limit) break;
    if (*live && (*live)->calibration_id() == r.calibration_id) {
      *out->add_calibrations() = **live;
      live_used = true;
      continue;
    }
    auto t = FromRecord(r);
    if (!t.ok()) return ToGrpc(t.status());
    const auto dev = std::find_if(devices.begin(), devices.end(), [&](const DeviceRecord& d) { return d.device_id == r.device_id; });
    FillTag(**t, dev == devices.end() ? nullptr : &*dev, 0, out->add_calibrations());
  }
  if (*live && !live_used &&
      (out->calibrations().empty() || out->calibrations(0).started_at_ms() <= (*live)->started_at_ms())) {
    *out->mutable_calibrations()->Add() = **live;
    std::rotate(out->mutable_calibrations()->begin(), out->mutable_calibrations()->end() - 1,
                out->mutable_calibrations()->end());
    if (size_t(out->calibrations_size()) > limit) out->mutable_calibrations()->RemoveLast();
  }
  return grpc::Status::OK;
}

grpc::Status CalibrationServiceImpl::CalibrateTag(grpc::ServerContext* ctx, const api::CalibrateTagRequest* req,
                                                  api::TagCalibration* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (d_.gateway == nullptr) return NoGateway("calibrate tag");
  if (req->device_id() == 0) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "device_id: required");
  if (!(req->duration_s() >= 0)) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "duration_s: must be >= 0");
  TagCalibrationRequest r;
  r.tag = req->device_id();
  r.point_m = Eigen::Vector3d(req->x_m(), req->y_m(), req->z_m());
  r.duration_s = req->duration_s() == 0 ? 10.0 : req->duration_s();
  r.who = who;
  std::future<Result<ControlReply>> f = d_.gateway->StartTagCalibration(r);
  if (f.wait_for(d_.timeout) != std::future_status::ready) return BackendTimeout("calibrate tag");
  Result<ControlReply> reply = f.get();
  if (!reply.ok()) return ToGrpc(reply.status());
  return ReadTag(reply->tag_calibration, out);
}

grpc::Status CalibrationServiceImpl::GetTagCalibration(grpc::ServerContext* ctx, const api::GetTagCalibrationRequest* req,
                                                       api::TagCalibration* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (d_.gateway == nullptr) return NoGateway("get tag calibration");
  return ReadTag(req->calibration_id(), out);
}

grpc::Status CalibrationServiceImpl::AcceptTagCalibration(grpc::ServerContext* ctx,
                                                          const api::AcceptTagCalibrationRequest* req,
                                                          api::TagCalibration* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (d_.gateway == nullptr) return NoGateway("accept tag calibration");
  if (req->calibration_id() == 0) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "calibration_id: required");
  std::future<Result<ControlReply>> f = d_.gateway->AcceptTagCalibration(req->calibration_id(), req->force(), who);
  if (f.wait_for(d_.timeout) != std::future_status::ready) return BackendTimeout("accept tag calibration");
  Result<ControlReply> reply = f.get();
  if (!reply.ok()) return ToGrpc(reply.status());
  return ReadTag(req->calibration_id(), out);
}

}  // namespace uwb
