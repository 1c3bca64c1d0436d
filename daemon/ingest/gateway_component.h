// GatewayComponent: runs the Gateway (gateway.h) inside uwbd's Daemon. The operator reaches it
// through the public API (daemon/api), which calls its GatewayControl and RunOnStore.
#pragma once

#include <functional>
#include <memory>

#include "daemon/app/component.h"
#include "daemon/ingest/gateway.h"

namespace uwb {

class GatewayComponent final : public Component {
 public:
  const char* name() const override { return "gateway"; }
  Status Start(DaemonContext& ctx) override;
  // Live settings: enroll, position_history_retention_days, position_batch_ms,
  // position_downsample_ms, position_downsample_after_hours.
  void Reload(const Settings& settings, const std::vector<SettingChange>& changes) override;
  void Stop() override;
  // The running gateway (after Start), e.g. for the API component.
  Gateway* gateway() { return gateway_.get(); }
  // Before Start: where rollout events go (uwbd: PublishRolloutEvent on the hub). Store thread.
  using RolloutEventSink = std::function<void(PositionHub&, const RolloutEventRecord&)>;
  void SetRolloutEventSink(RolloutEventSink sink) { rollout_events_ = std::move(sink); }

 private:
  std::unique_ptr<Gateway> gateway_;
  RolloutEventSink rollout_events_;
};

}  // namespace uwb
