#include "daemon/mqtt/mqtt_component.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include "daemon/mqtt/mqtt_publisher.h"
#include "daemon/store/store.h"

namespace uwb {

MqttComponent::MqttComponent(std::string version, std::function<void(std::function<void(Store&)>)> post_to_store)
    : version_(std::move(version)), post_to_store_(std::move(post_to_store)) {}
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
  if (post_to_store_) {
    timer_ = std::make_unique<boost::asio::steady_timer>(ctx.io);
    ArmDevicePoll();
  }
  const MqttOptions& o = publisher_->options();
  spdlog::info("mqtt: publishing to {} as {} ({} layout, prefix {}, qos {})", o.url, o.client_id,
               o.layout == MqttTopicLayout::kPans ? "pans" : "native", o.prefix, o.qos);
  return Status::Ok();
}

void MqttComponent::ArmDevicePoll() {
  timer_->expires_after(std::chrono::seconds(2));
  timer_->async_wait([this](const boost::system::error_code& ec) {
    if (ec) return;  // cancelled: Stop()
    std::weak_ptr<MqttPublisher> weak = publisher_;
    post_to_store_([weak](Store& store) {
      auto p = weak.lock();
      if (!p) return;
      Result<std::vector<DeviceRecord>> devices = store.ListDevices();
      if (!devices.ok()) return;  // the next poll tries again
      const int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                                 std::chrono::system_clock::now().time_since_epoch()).count();
      p->OfferDevices(std::move(devices).value(), now_ms);
    });
    ArmDevicePoll();
  });
}

void MqttComponent::Stop() {
  if (timer_) timer_->cancel();
  if (publisher_) publisher_->Stop();
}

}  // namespace uwb
