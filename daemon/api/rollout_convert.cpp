#include "daemon/api/rollout_convert.h"

#include <google/protobuf/util/json_util.h>

#include "daemon/ota/rollout_engine.h"

namespace uwb {

namespace api = ::uwb::v1::api;

void RolloutToProto(const StoredRollout& s, bool with_boards, api::Rollout* out) {
  const RolloutRecord& r = s.rollout;
  out->set_id(r.id);
  out->set_image_id(r.image_id);
  out->set_image_version(r.image_version);
  switch (r.target.kind) {
    case RolloutTargetKind::kRole: out->mutable_target()->set_role(r.target.value); break;
    case RolloutTargetKind::kHardwareRevision: out->mutable_target()->set_hardware_revision(r.target.value); break;
    case RolloutTargetKind::kBoards:
      for (uint64_t b : r.target.boards) out->mutable_target()->mutable_boards()->add_board_ids(b);
      break;
  }
  out->set_waves(WavesText(r.waves));
  out->set_max_failure_ratio(r.max_failure_ratio);
  out->set_max_anchors_down(r.max_anchors_down);
  out->set_download_timeout_s(static_cast<uint32_t>(r.download_timeout_ms / 1000));
  out->set_apply_timeout_s(static_cast<uint32_t>(r.apply_timeout_ms / 1000));
  out->set_apply_delay_ms(r.apply_delay_ms);
  out->set_apply_not_before_ms(r.apply_not_before_ms);
  out->set_state(static_cast<api::RolloutState>(static_cast<int>(r.state) + 1));
  out->set_current_wave(r.current_wave + 1);
  out->set_reason(r.reason);
  out->set_created_by(r.created_by);
  out->set_created_at_ms(r.created_at_ms);
  out->set_updated_at_ms(r.updated_at_ms);
  for (const WaveProgress& w : WavesOf(s)) {
    api::WaveProgress* o = out->add_wave_progress();
    o->set_wave(w.wave + 1);
    o->set_boards(w.boards);
    o->set_queued(w.queued);
    o->set_in_progress(w.in_progress);
    o->set_succeeded(w.succeeded);
    o->set_failed(w.failed);
    o->set_skipped(w.skipped);
    o->set_started(w.started);
    o->set_finished(w.finished);
  }
  if (!with_boards) return;
  for (const RolloutBoardRecord& b : s.boards) {
    api::RolloutBoard* o = out->add_boards();
    o->set_board_id(b.device_id);
    o->set_wave(b.wave + 1);
    o->set_anchor(b.anchor);
    o->set_site_id(b.site_id);
    o->set_state(static_cast<api::BoardRolloutState>(static_cast<int>(b.state) + 1));
    o->set_reason(b.reason);
    o->set_from_version(b.from_version);
    o->set_bytes_received(b.bytes_received);
    o->set_updated_at_ms(b.updated_at_ms);
  }
}

void RolloutEventToProto(const RolloutEventRecord& e, api::RolloutEvent* out) {
  out->set_seq(e.seq);
  out->set_rollout_id(e.rollout_id);
  out->set_board_id(e.device_id);
  out->set_at_ms(e.at_ms);
  out->set_state(e.state);
  out->set_detail(e.detail);
}

void PublishRolloutEvent(PositionHub& hub, const RolloutEventRecord& e) {
  api::RolloutEvent m;
  RolloutEventToProto(e, &m);
  HubEvent h;
  h.topic = kRolloutTopic;
  if (!google::protobuf::util::MessageToJsonString(m, &h.json).ok()) return;
  hub.PublishEvent(h);
}

}  // namespace uwb
