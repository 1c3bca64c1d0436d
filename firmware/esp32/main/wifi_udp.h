// WifiUdp: hal::Udp over esp_wifi (station) and one lwIP BSD UDP socket.
//
// Start() joins the provisioned network (reconnecting after every disconnect) and opens a
// non-blocking socket on an ephemeral port. Send() is sendto() to the gateway; Receive() is
// recvfrom(MSG_DONTWAIT) and drops datagrams from anyone but the gateway. The link state comes
// from the Wi-Fi/IP events (esp_event task), read atomically.
// Threading: Send/Receive/SetGateway from the firmware task. Memory: one fixed receive buffer.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "esp_err.h"
#include "esp_event.h"
#include "firmware/hal/udp.h"

namespace uwb::esp32 {

class WifiUdp final : public hal::Udp {
 public:
  // nvs_flash_init() must have run. `ssid` 1..32 bytes, `password` 0..64 (empty: open network).
  esp_err_t Start(const char* ssid, const char* password);
  bool link_up() const { return link_up_.load(); }

  Status SetGateway(const hal::UdpEndpoint& gateway) override;
  Status Send(const uint8_t* data, size_t len) override;
  Result<size_t> Receive(uint8_t* out, size_t capacity) override;

 private:
  static void OnEvent(void* arg, esp_event_base_t base, int32_t id, void* data);

  int sock_ = -1;
  hal::UdpEndpoint gateway_;
  bool has_gateway_ = false;
  std::atomic<bool> link_up_{false};
  std::array<uint8_t, hal::kMaxDatagramBytes + 1> rx_{};
};

}  // namespace uwb::esp32
