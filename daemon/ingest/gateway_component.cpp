#include "daemon/ingest/gateway_component.h"

#include "daemon/firmware/release_key_file.h"

namespace uwb {

Status GatewayComponent::Start(DaemonContext& ctx) {
  GatewayOptions o;
  o.state_dir = ctx.settings.state_dir;
  o.bind = ctx.settings.bind;
  o.udp_port = ctx.settings.udp_port;
  o.enroll = ctx.settings.enroll;
  o.auto_approve_per_minute = ctx.settings.enroll_auto_per_minute;
  o.auto_approve_max_total = ctx.settings.enroll_auto_max_total;
  o.survey = ctx.settings.survey;
  o.history_retention_days = ctx.settings.position_history_retention_days;
  o.history_batch_ms = ctx.settings.position_batch_ms;
  o.history_downsample_ms = ctx.settings.position_downsample_ms;
  o.history_downsample_after_hours = ctx.settings.position_downsample_after_hours;
  for (const std::string& path : SplitList(ctx.settings.ota_release_keys)) {
    Result<ota::ReleasePublicKey> key = ReadReleasePublicKey(path);
    if (!key.ok()) return Status(key.status().code(), "ota_release_keys: " + std::string(key.status().message()));
    o.firmware.trusted_keys.push_back(*key);
  }
  Result<std::vector<uint16_t>> revisions = ParseHardwareRevisions(ctx.settings.ota_hardware_revisions);
  if (!revisions.ok()) {
    return Status(revisions.status().code(), "ota_hardware_revisions: " + std::string(revisions.status().message()));
  }
  o.firmware.hardware_revisions = *revisions;
  o.ota.board_rate_bytes_per_s = ctx.settings.ota_board_rate_bytes_per_s;
  o.ota.site_rate_bytes_per_s = ctx.settings.ota_site_rate_bytes_per_s;
  gateway_ = std::make_unique<Gateway>(o, ctx.gateway_key, &ctx.metrics, &ctx.hub);
  if (rollout_events_) {
    gateway_->SetRolloutEventSink(
        [sink = rollout_events_, hub = &ctx.hub](const RolloutEventRecord& e) { sink(*hub, e); });
  }
  if (Status st = gateway_->Start(); !st.ok()) {
    gateway_.reset();
    return st;
  }
  return Status::Ok();
}

void GatewayComponent::Reload(const Settings& settings, const std::vector<SettingChange>& changes) {
  (void)changes;
  if (!gateway_) return;
  gateway_->SetEnrollMode(settings.enroll);
  gateway_->SetHistoryOptions(settings.position_history_retention_days, settings.position_batch_ms,
                              settings.position_downsample_ms, settings.position_downsample_after_hours);
}

void GatewayComponent::Stop() {
  if (gateway_) gateway_->Stop();
}

}  // namespace uwb
