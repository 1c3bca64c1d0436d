// RolloutService: the rollout engine (issue 14) over gRPC / REST. The engine runs on the store
// thread, so every call goes there (api_util::Call).
#include <google/protobuf/util/json_util.h>

#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"
#include "daemon/api/rollout_convert.h"
#include "daemon/ota/rollout_engine.h"

namespace uwb {

using api_util::Call;
using api_util::RunWatchLoop;

namespace {

grpc::Status NoEngine() {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, "rollouts: no rollout engine in this uwbd (no gateway core)");
}

Result<RolloutRequest> FromProto(const api::CreateRolloutRequest& in, const std::string& who) {
  RolloutRequest q;
  q.image_id = in.image_id();
  switch (in.target().kind_case()) {
    case api::RolloutTarget::kRole:
      q.target.kind = RolloutTargetKind::kRole;
      q.target.value = in.target().role();
      break;
    case api::RolloutTarget::kHardwareRevision:
      q.target.kind = RolloutTargetKind::kHardwareRevision;
      q.target.value = in.target().hardware_revision();
      break;
    case api::RolloutTarget::kBoards:
      q.target.kind = RolloutTargetKind::kBoards;
      q.target.boards.assign(in.target().boards().board_ids().begin(), in.target().boards().board_ids().end());
      break;
    default:
      return Status(StatusCode::kInvalidArgument, "target: one of role, hardware_revision or boards is required");
  }
  if (!in.waves().empty()) q.waves = in.waves();
  if (in.has_max_failure_ratio()) q.max_failure_ratio = in.max_failure_ratio().value();
  if (in.max_anchors_down() != 0) q.max_anchors_down = in.max_anchors_down();
  if (in.download_timeout_s() != 0) q.download_timeout_ms = int64_t{in.download_timeout_s()} * 1000;
  if (in.apply_timeout_s() != 0) q.apply_timeout_ms = int64_t{in.apply_timeout_s()} * 1000;
  q.apply_delay_ms = in.apply_delay_ms();
  q.apply_not_before_ms = in.apply_not_before_ms();
  q.start = !in.start_paused();
  q.who = who;
  return q;
}

grpc::Status Answer(const grpc::Status& st, const std::optional<Result<StoredRollout>>& r, api::Rollout* out) {
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  RolloutToProto(r->value(), true, out);
  return grpc::Status::OK;
}

}  // namespace

grpc::Status RolloutServiceImpl::CreateRollout(grpc::ServerContext* ctx, const api::CreateRolloutRequest* req,
                                               api::Rollout* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (d_.rollouts == nullptr) return NoEngine();
  Result<RolloutRequest> q = FromProto(*req, who);
  if (!q.ok()) return ToGrpc(q.status());
  RolloutEngine* e = d_.rollouts;
  auto [st, r] = Call<Result<StoredRollout>>(d_, "create rollout", [e, q = *q](Store&) { return e->Create(q); });
  return Answer(st, r, out);
}

grpc::Status RolloutServiceImpl::ListRollouts(grpc::ServerContext* ctx, const api::ListRolloutsRequest*,
                                              api::ListRolloutsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (d_.rollouts == nullptr) return NoEngine();
  RolloutEngine* e = d_.rollouts;
  auto [st, r] = Call<std::vector<StoredRollout>>(d_, "list rollouts", [e](Store&) { return e->List(); });
  UWB_API_RETURN_IF_ERROR(st);
  for (const StoredRollout& s : *r) RolloutToProto(s, false, out->add_rollouts());
  return grpc::Status::OK;
}

grpc::Status RolloutServiceImpl::GetRollout(grpc::ServerContext* ctx, const api::GetRolloutRequest* req,
                                            api::Rollout* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (d_.rollouts == nullptr) return NoEngine();
  if (req->id() == 0) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "id: required (1..)");
  RolloutEngine* e = d_.rollouts;
  const uint32_t id = req->id();
  auto [st, r] = Call<Result<StoredRollout>>(d_, "get rollout", [e, id](Store&) { return e->Get(id); });
  return Answer(st, r, out);
}

grpc::Status RolloutServiceImpl::Act(grpc::ServerContext* ctx, uint32_t id, Action action, api::Rollout* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (d_.rollouts == nullptr) return NoEngine();
  if (id == 0) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "id: required (1..)");
  RolloutEngine* e = d_.rollouts;
  auto [st, r] = Call<Result<StoredRollout>>(d_, "rollout action", [e, id, action, who](Store&) {
    switch (action) {
      case Action::kPause: return e->Pause(id, who);
      case Action::kResume: return e->Resume(id, who);
      case Action::kAbort: break;
    }
    return e->Abort(id, who);
  });
  return Answer(st, r, out);
}

grpc::Status RolloutServiceImpl::PauseRollout(grpc::ServerContext* ctx, const api::RolloutActionRequest* req,
                                              api::Rollout* out) {
  return Act(ctx, req->id(), Action::kPause, out);
}
grpc::Status RolloutServiceImpl::ResumeRollout(grpc::ServerContext* ctx, const api::RolloutActionRequest* req,
                                               api::Rollout* out) {
  return Act(ctx, req->id(), Action::kResume, out);
}
grpc::Status RolloutServiceImpl::AbortRollout(grpc::ServerContext* ctx, const api::RolloutActionRequest* req,
                                              api::Rollout* out) {
  return Act(ctx, req->id(), Action::kAbort, out);
}

grpc::Status RolloutServiceImpl::ListRolloutEvents(grpc::ServerContext* ctx, const api::ListRolloutEventsRequest* req,
                                                   api::ListRolloutEventsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (req->limit() > 5000) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "limit: at most 5000");
  const uint32_t id = req->id();
  const int64_t after = req->after_seq();
  const size_t limit = req->limit() == 0 ? 500 : req->limit();
  auto [st, r] = Call<Result<std::vector<RolloutEventRecord>>>(
      d_, "list rollout events", [id, after, limit](Store& s) { return s.RolloutEvents(id, after, limit); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const RolloutEventRecord& e : r->value()) RolloutEventToProto(e, out->add_events());
  return grpc::Status::OK;
}

grpc::Status RolloutServiceImpl::WatchRolloutEvents(grpc::ServerContext* ctx, const api::WatchRolloutEventsRequest* req,
                                                    grpc::ServerWriter<api::RolloutEvent>* writer) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (d_.hub == nullptr) return grpc::Status(grpc::StatusCode::UNAVAILABLE, "no hub");
  std::shared_ptr<EventSubscription> sub = d_.hub->SubscribeEvents(d_.watch_queue);
  ctx->AddInitialMetadata("uwb-stream", "open");  // ws_stream.h: the REST side upgrades on this
  writer->SendInitialMetadata();
  HubEvent h;
  api::RolloutEvent msg;
  const grpc::Status result = RunWatchLoop(
      d_, ctx, stopping_, "hub closed", [&](auto timeout) { return sub->Pop(&h, timeout); },
      [&] { return sub->closed(); },
      [&] {
        if (h.topic != kRolloutTopic) return true;
        msg.Clear();
        if (!google::protobuf::util::JsonStringToMessage(h.json, &msg).ok()) return true;
        if (req->id() != 0 && msg.rollout_id() != req->id()) return true;
        return writer->Write(msg);
      });
  d_.hub->UnsubscribeEvents(sub);
  return result;
}

}  // namespace uwb
