// NimbleBle: hal::BleTransport over the NimBLE host of ESP-IDF: one GATT service with the two
// characteristics of firmware/app/ble_config_codec.h, advertised under the board's name.
//
// UUIDs (this platform's; the codec defines only the values):
//   service          6e5f0001-1b0c-4f7e-9a5d-7c2b8e3f0a10
//   kBleAnchorTable  6e5f0002-1b0c-4f7e-9a5d-7c2b8e3f0a10  read, write, notify
//   kBleGateway      6e5f0003-1b0c-4f7e-9a5d-7c2b8e3f0a10  read, write, notify
// GATT accesses arrive on the NimBLE host task. hal/ble.h wants them on the firmware's context, so
// the access callback parks the request, notifies the firmware task (kEventBle) and waits (at most
// kAccessTimeoutMs) for Service(), which the firmware task calls: the handler runs there. One
// connection at a time (the paper's desktop tool); advertising restarts on disconnect.
// Threading: Start/Stop/Notify/Service from the firmware task; callbacks on the host task touch
// only the parked request and atomics. The stack is initialised once (Stop() only stops advertising
// and drops the connection), so Board::Boot() may Stop()/Start() it on every reboot command.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "firmware/hal/ble.h"
#include "freertos/FreeRTOS.h"
#include "freertos/semphr.h"
#include "freertos/task.h"

struct ble_gap_event;
struct ble_gatt_access_ctxt;

namespace uwb::esp32 {

class NimbleBle final : public hal::BleTransport {
 public:
  static constexpr uint32_t kAccessTimeoutMs = 200;

  // `task` receives kEventBle; `name` is the advertised device name (copied by NimBLE).
  NimbleBle(TaskHandle_t task, const char* name) : task_(task), name_(name) {}

  Status Start(hal::BleGattHandler* handler) override;
  void Stop() override;
  bool connected() const override { return connected_.load(); }
  Status Notify(uint16_t id, const uint8_t* data, size_t len) override;

  // From the firmware task after kEventBle.
  void Service();

 private:
  enum class Op : uint8_t { kRead, kWrite };
  static int Access(uint16_t conn, uint16_t attr, ble_gatt_access_ctxt* ctxt, void* arg);
  static int GapEvent(ble_gap_event* event, void* arg);
  static void OnSync();
  static void HostTask(void* param);
  void Advertise();

  TaskHandle_t task_;
  const char* name_;
  hal::BleGattHandler* handler_ = nullptr;
  bool stack_up_ = false;
  std::atomic<bool> advertising_wanted_{false};
  std::atomic<bool> connected_{false};
  std::atomic<bool> connection_changed_{false};
  std::atomic<uint16_t> conn_handle_{0};
  uint8_t own_addr_type_ = 0;

  // The parked GATT access (host task -> firmware task).
  std::atomic<bool> pending_{false};
  Op op_ = Op::kRead;
  uint16_t id_ = 0;
  uint8_t value_[hal::kMaxGattValueBytes] = {};
  size_t len_ = 0;
  int att_error_ = 0;
  StaticSemaphore_t done_buf_;
  SemaphoreHandle_t done_ = nullptr;
};

}  // namespace uwb::esp32
