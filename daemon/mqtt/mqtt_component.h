// MqttComponent: runs the MqttPublisher in uwbd when mqtt_url is set (docs/mqtt.md); otherwise does
// nothing. Adds "mqtt" to /healthz. Settings are read at Start() (all mqtt_* need a restart).
// Thread-safety: the Component life cycle, on the io thread.
#pragma once

#include <memory>
#include <string>

#include "daemon/app/component.h"

namespace uwb {

class MqttPublisher;

class MqttComponent final : public Component {
 public:
  explicit MqttComponent(std::string version);
  ~MqttComponent() override;
  const char* name() const override { return "mqtt"; }
  Status Start(DaemonContext& ctx) override;
  void Stop() override;

 private:
  std::string version_;
  std::shared_ptr<MqttPublisher> publisher_;
};

}  // namespace uwb
