// OmloxHubComponent: runs the OmloxHubPush in uwbd when omlox_hub_url is set (docs/omlox.md
// "Pushing to an omlox hub"); otherwise does nothing. Adds "omlox_hub" to /healthz. Settings are
// read at Start() (every omlox_hub_* needs a restart).
// Thread-safety: the Component life cycle, on the io thread.
#pragma once

#include <memory>

#include "daemon/app/component.h"
#include "daemon/omlox/omlox_hub_push.h"

namespace uwb {

// The pusher's options from the settings (reads omlox_hub_token_file); kInvalidArgument /
// kNotFound naming the setting.
Status OmloxHubPushOptionsFromSettings(const Settings& s, OmloxHubPushOptions* out);

class OmloxHubComponent final : public Component {
 public:
  const char* name() const override { return "omlox-hub"; }
  Status Start(DaemonContext& ctx) override;
  void Stop() override;

 private:
  std::shared_ptr<OmloxHubPush> push_;
};

}  // namespace uwb
