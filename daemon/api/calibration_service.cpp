// CalibrationService: the calibration run of GatewayCore (issue 13) over gRPC / REST.
#include <memory>

#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"
#include "daemon/core/calibration_run.h"

namespace uwb {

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
  api::CalibrationPlan* plan = out->mutable_plan();
  plan->set_superframe_period_us(p.plan.superframe_period_us);
  plan->set_slot_length_us(p.plan.slot_length_us);
  plan->set_initiators(p.plan.initiators);
  plan->set_peers_per_slot(p.plan.peers_per_slot);
  plan->set_slots_per_initiator(p.plan.slots_per_initiator);
  plan->set_ranging_s(p.plan.ranging_s);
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

grpc::Status NoGateway(const char* what) {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, std::string(what) + ": no gateway core runs in this process");
}

}  // namespace

grpc::Status CalibrationServiceImpl::Read(uint32_t run_id, api::CalibrationRun* out) {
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
  if (!*found) {
    return grpc::Status(grpc::StatusCode::NOT_FOUND,
                        run_id == 0 ? std::string("no calibration run yet")
                                    : "calibration run " + std::to_string(run_id) + ": unknown (not the latest run)");
  }
  *out = *msg;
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

}  // namespace uwb
