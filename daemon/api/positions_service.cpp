// PositionsService: latest positions, history and the live stream from the PositionHub.
#include <chrono>
#include <unordered_set>

#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"

namespace uwb {

using api_util::Call;
using api_util::RunWatchLoop;

namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void ToProto(const PositionRecord& r, api::PositionSample* out) {
  out->set_tag_id(r.tag_id);
  out->set_t_ns(r.t_ns);
  out->set_source(r.source == PositionSource::kTag ? api::POSITION_SOURCE_TAG : api::POSITION_SOURCE_SERVER);
  out->mutable_position()->set_x_m(r.x_m);
  out->mutable_position()->set_y_m(r.y_m);
  out->mutable_position()->set_z_m(r.z_m);
  for (double c : r.cov_m2) out->add_covariance_m2(c);
  out->set_quality(r.quality);
}

void ToProto(const PositionEstimate& e, api::Estimate* out) {
  out->set_valid(e.valid);
  if (!e.valid) return;
  out->mutable_position()->set_x_m(static_cast<double>(e.position_m.x()));
  out->mutable_position()->set_y_m(static_cast<double>(e.position_m.y()));
  out->mutable_position()->set_z_m(static_cast<double>(e.position_m.z()));
  const Matrix3& c = e.covariance_m2;
  for (auto [i, j] : {std::pair{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}}) {
    out->add_covariance_m2(static_cast<double>(c(i, j)));
  }
}

void ToProto(const PositionUpdate& u, api::PositionUpdate* out) {
  out->set_tag_id(u.tag_device_id);
  out->set_t_ns(u.t_ns);
  ToProto(u.server, out->mutable_server());
  ToProto(u.tag, out->mutable_tag());
  out->set_discrepancy_m(u.discrepancy_m);
  out->set_discrepancy_normalised(u.discrepancy_normalised);
  switch (u.cross_check) {
    case CrossCheckState::kNoData: out->set_cross_check(api::CROSS_CHECK_NO_DATA); break;
    case CrossCheckState::kAgree: out->set_cross_check(api::CROSS_CHECK_AGREE); break;
    case CrossCheckState::kDiverged: out->set_cross_check(api::CROSS_CHECK_DIVERGED); break;
  }
  out->set_diverged_since_ns(u.diverged_since_ns);
  out->set_asked_rate_hz(u.asked_rate_hz);
  out->set_achieved_rate_hz(u.achieved_rate_hz);
  for (size_t i = 0; i < u.measurement_count && i < u.measurements.size(); ++i) {
    const AnchorMeasurementStatus& m = u.measurements[i];
    api::AnchorMeasurement* o = out->add_measurements();
    o->set_anchor_device_id(m.anchor_device_id);
    o->set_result(MeasurementResultName(m.status.result));
    o->set_innovation_m(static_cast<double>(m.status.innovation_m));
    o->set_test_ratio(static_cast<double>(m.status.test_ratio));
  }
}

}  // namespace

grpc::Status PositionsServiceImpl::GetLatestPositions(grpc::ServerContext* ctx, const api::GetLatestPositionsRequest*,
                                                      api::GetLatestPositionsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  auto [st, r] = Call<Result<std::vector<PositionRecord>>>(d_, "latest positions",
                                                                [](Store& s) { return s.LatestPositions(); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const auto& p : r->value()) ToProto(p, out->add_positions());
  return grpc::Status::OK;
}

grpc::Status PositionsServiceImpl::ListPositionHistory(grpc::ServerContext* ctx,
                                                       const api::ListPositionHistoryRequest* req,
                                                       api::ListPositionHistoryResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (req->tag_id() == 0) return InvalidField("tag_id", "required (non-zero)");
  if (req->limit() > 100000) return InvalidField("limit", "at most 100000");
  const int64_t t1 = req->end_ns() == 0 ? NowNs() + 1 : req->end_ns();
  if (req->start_ns() > t1) return InvalidField("start_ns", "after end_ns");
  std::optional<PositionSource> source;
  switch (req->source()) {
    case api::POSITION_SOURCE_SERVER: source = PositionSource::kServer; break;
    case api::POSITION_SOURCE_TAG: source = PositionSource::kTag; break;
    case api::POSITION_SOURCE_UNSPECIFIED: break;
    default: return InvalidField("source", "unknown value");
  }
  const uint64_t tag = req->tag_id();
  const int64_t t0 = req->start_ns();
  const size_t limit = req->limit() == 0 ? 1000 : req->limit();
  auto [st, r] = Call<Result<std::vector<PositionRecord>>>(
      d_, "position history", [=](Store& s) { return s.QueryPositions(tag, t0, t1, limit, source); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const auto& p : r->value()) ToProto(p, out->add_positions());
  return grpc::Status::OK;
}

grpc::Status PositionsServiceImpl::WatchPositions(grpc::ServerContext* ctx, const api::WatchPositionsRequest* req,
                                                  grpc::ServerWriter<api::PositionUpdate>* writer) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  if (d_.hub == nullptr) return grpc::Status(grpc::StatusCode::UNAVAILABLE, "no position hub");
  const std::unordered_set<uint64_t> tags(req->tag_ids().begin(), req->tag_ids().end());
  SubscriptionOptions opts;
  opts.capacity = d_.watch_queue;
  opts.name = "api-watch:" + ctx->peer();
  std::shared_ptr<Subscription> sub = d_.hub->Subscribe(std::move(opts));
  // Tell the client the stream is up (headers), so it can tell "connected, no data" from "connecting".
  ctx->AddInitialMetadata("uwb-stream", "open");  // ws_stream.h: the REST side upgrades on this
  writer->SendInitialMetadata();
  uint64_t reported_drops = 0;
  PositionUpdate u;
  api::PositionUpdate msg;
  const grpc::Status result = RunWatchLoop(
      d_, ctx, stopping_, "position hub closed", [&](auto timeout) { return sub->Pop(&u, timeout); },
      [&] { return sub->closed(); },
      [&] {
        if (!tags.empty() && tags.count(u.tag_device_id) == 0) return true;
        msg.Clear();
        ToProto(u, &msg);
        const uint64_t drops = sub->dropped();
        msg.set_dropped_before(drops - reported_drops);
        reported_drops = drops;
        return writer->Write(msg);
      });
  d_.hub->Unsubscribe(sub);
  return result;
}

}  // namespace uwb
