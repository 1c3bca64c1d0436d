#include "daemon/mqtt/mqtt_component.h"

#include <spdlog/spdlog.h>

#include "daemon/mqtt/mqtt_publisher.h"

namespace uwb {

MqttComponent::MqttComponent(std::string version) : version_(std::move(version)) {}
MqttComponent::~MqttComponent() = default;

Status MqttComponent::Start(DaemonContext& ctx) {
  if (!MqttEnabled(ctx.settings)) return Status::Ok();
  MqttOptions options;
  if (Status st = MqttOptionsFromSettings(ctx.settings, version_, &options); !st.ok()) return st;
  publisher_ = std::make_shared<MqttPublisher>(std::move(options), &ctx.hub, &ctx.metrics);
  if (Status st = publisher_->Start(); !st.ok()) return st;
  std::weak_ptr<MqttPublisher> weak = publisher_;
  ctx.add_health_section("mqtt", [weak] {
    auto p = weak.lock();
    return p ? p->HealthJson() : std::string("{\"state\":\"stopped\"}");
  });
  const MqttOptions& o = publisher_->options();
  spdlog::info("mqtt: publishing to {} as {} ({} layout, prefix {}, qos {})", o.url, o.client_id,
               o.layout == MqttTopicLayout::kPans ? "pans" : "native", o.prefix, o.qos);
  return Status::Ok();
}

void MqttComponent::Stop() {
  if (publisher_) publisher_->Stop();
}

}  // namespace uwb
