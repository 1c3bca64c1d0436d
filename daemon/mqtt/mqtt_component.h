// MqttComponent: runs the MqttPublisher in uwbd when mqtt_url is set (docs/mqtt.md); otherwise does
// nothing. Adds "mqtt" to /healthz. Settings are read at Start() (all mqtt_* need a restart).
// Device status: every 2 s a timer on the io thread posts a Store::ListDevices to the store thread,
// which hands the snapshot, with the boards' OTA statuses, to the publisher
// (MqttPublisher::OfferDevices, never blocking). Every new OTA status also goes to the publisher
// as it arrives (MqttPublisher::OfferDeviceOta, from the DeviceOtaTable's listener on the store
// thread; with the board's record from the Store when no snapshot had the board yet), so each OTA
// state change is published.
// Thread-safety: the Component life cycle, on the io thread.
#pragma once

#include <boost/asio/steady_timer.hpp>
#include <functional>
#include <memory>
#include <string>

#include "daemon/app/component.h"

namespace uwb {

class DeviceOtaTable;
class MqttPublisher;
class Store;

class MqttComponent final : public Component {
 public:
  // `post_to_store` runs work on the thread owning the Store (as ApiBackend::post_to_store); empty:
  // no device status topics. Device records are read every 2 s. `device_ota` (evaluated at Start;
  // empty or null: no "ota" objects): the gateway's DeviceOtaTable, used on that same thread only.
  MqttComponent(std::string version, std::function<void(std::function<void(Store&)>)> post_to_store = {},
                std::function<DeviceOtaTable*()> device_ota = {});
  ~MqttComponent() override;
  const char* name() const override { return "mqtt"; }
  Status Start(DaemonContext& ctx) override;
  void Stop() override;

 private:
  void ArmDevicePoll();

  std::string version_;
  std::function<void(std::function<void(Store&)>)> post_to_store_;
  std::function<DeviceOtaTable*()> device_ota_fn_;
  DeviceOtaTable* device_ota_ = nullptr;  // store thread only
  std::unique_ptr<boost::asio::steady_timer> timer_;
  std::shared_ptr<MqttPublisher> publisher_;
};

}  // namespace uwb
