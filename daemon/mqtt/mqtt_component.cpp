#include "daemon/mqtt/mqtt_component.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include "daemon/mqtt/mqtt_publisher.h"
#include "daemon/ota/device_ota_table.h"
#include "daemon/store/store.h"

namespace uwb {

MqttComponent::MqttComponent(std::string version, std::function<void(std::function<void(Store&)>)> post_to_store,
                             std::function<DeviceOtaTable*()> device_ota)
    : version_(std::move(version)), post_to_store_(std::move(post_to_store)), device_ota_fn_(std::move(device_ota)) {}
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
    device_ota_ = device_ota_fn_ ? device_ota_fn_() : nullptr;
    if (device_ota_ != nullptr) {
      std::weak_ptr<MqttPublisher> weak = publisher_;
      // The listener runs on the store thread, inside DeviceOtaTable::Apply: the Store is at hand
      // there for the record of a board no snapshot has had yet.
      post_to_store_([table = device_ota_, weak](Store& store) {
        table->set_listener([weak, &store](uint64_t id, const DeviceOtaStatus& status) {
          auto p = weak.lock();
          if (!p) return;
          std::optional<DeviceRecord> record;
          if (!p->KnowsDevice(id)) {
            if (Result<DeviceRecord> r = store.GetDevice(id); r.ok()) record = std::move(r).value();
          }
          p->OfferDeviceOta(id, status, std::move(record));
        });
      });
    }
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
    post_to_store_([weak, table = device_ota_](Store& store) {
      auto p = weak.lock();
      if (!p) return;
      Result<std::vector<DeviceRecord>> devices = store.ListDevices();
      if (!devices.ok()) return;  // the next poll tries again
      const int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                                 std::chrono::system_clock::now().time_since_epoch()).count();
      p->OfferDevices(std::move(devices).value(), now_ms,
                      table != nullptr ? table->all() : std::unordered_map<uint64_t, DeviceOtaStatus>{});
    });
    ArmDevicePoll();
  });
}

void MqttComponent::Stop() {
  if (timer_) timer_->cancel();
  if (device_ota_ != nullptr) {
    // The listener holds the publisher weakly: one that runs before this does nothing.
    post_to_store_([table = device_ota_](Store&) { table->set_listener({}); });
    device_ota_ = nullptr;
  }
  if (publisher_) publisher_->Stop();
}

}  // namespace uwb
