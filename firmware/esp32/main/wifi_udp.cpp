#include "wifi_udp.h"

#include <cerrno>
#include <cstring>

#include "esp_log.h"
#include "esp_netif.h"
#include "esp_wifi.h"
#include "lwip/sockets.h"

namespace uwb::esp32 {
namespace {

constexpr const char* kTag = "uwb_wifi";

sockaddr_in ToSockaddr(const hal::UdpEndpoint& ep) {
  sockaddr_in a = {};
  a.sin_family = AF_INET;
  a.sin_port = htons(ep.port);
  std::memcpy(&a.sin_addr.s_addr, ep.ipv4, 4);  // network order bytes
  return a;
}

}  // namespace

esp_err_t WifiUdp::Start(const char* ssid, const char* password) {
  esp_err_t err = esp_netif_init();
  if (err != ESP_OK) return err;
  err = esp_event_loop_create_default();
  if (err != ESP_OK && err != ESP_ERR_INVALID_STATE) return err;  // INVALID_STATE: exists already
  esp_netif_create_default_wifi_sta();
  wifi_init_config_t init = WIFI_INIT_CONFIG_DEFAULT();
  err = esp_wifi_init(&init);
  if (err != ESP_OK) return err;
  err = esp_event_handler_instance_register(WIFI_EVENT, ESP_EVENT_ANY_ID, &WifiUdp::OnEvent, this, nullptr);
  if (err != ESP_OK) return err;
  err = esp_event_handler_instance_register(IP_EVENT, IP_EVENT_STA_GOT_IP, &WifiUdp::OnEvent, this, nullptr);
  if (err != ESP_OK) return err;

  wifi_config_t cfg = {};
  std::strncpy(reinterpret_cast<char*>(cfg.sta.ssid), ssid, sizeof cfg.sta.ssid);
  std::strncpy(reinterpret_cast<char*>(cfg.sta.password), password, sizeof cfg.sta.password);
  cfg.sta.threshold.authmode = password[0] != '\0' ? WIFI_AUTH_WPA2_PSK : WIFI_AUTH_OPEN;
  err = esp_wifi_set_mode(WIFI_MODE_STA);
  if (err == ESP_OK) err = esp_wifi_set_config(WIFI_IF_STA, &cfg);
  // Ranging needs low latency more than the few mW of modem sleep.
  if (err == ESP_OK) err = esp_wifi_set_ps(WIFI_PS_NONE);
  if (err == ESP_OK) err = esp_wifi_start();
  if (err != ESP_OK) return err;

  sock_ = socket(AF_INET, SOCK_DGRAM, IPPROTO_UDP);
  if (sock_ < 0) return ESP_FAIL;
  sockaddr_in any = {};
  any.sin_family = AF_INET;
  any.sin_addr.s_addr = htonl(INADDR_ANY);
  any.sin_port = 0;
  if (bind(sock_, reinterpret_cast<sockaddr*>(&any), sizeof any) != 0) return ESP_FAIL;
  const int flags = fcntl(sock_, F_GETFL, 0);
  if (fcntl(sock_, F_SETFL, flags | O_NONBLOCK) != 0) return ESP_FAIL;
  return ESP_OK;
}

void WifiUdp::OnEvent(void* arg, esp_event_base_t base, int32_t id, void* data) {
  auto* self = static_cast<WifiUdp*>(arg);
  if (base == WIFI_EVENT && id == WIFI_EVENT_STA_START) {
    esp_wifi_connect();
  } else if (base == WIFI_EVENT && id == WIFI_EVENT_STA_DISCONNECTED) {
    if (self->link_up_.exchange(false)) ESP_LOGW(kTag, "Wi-Fi lost, reconnecting");
    esp_wifi_connect();
  } else if (base == IP_EVENT && id == IP_EVENT_STA_GOT_IP) {
    const auto* got = static_cast<const ip_event_got_ip_t*>(data);
    ESP_LOGI(kTag, "Wi-Fi up, address " IPSTR, IP2STR(&got->ip_info.ip));
    self->link_up_.store(true);
  }
}

Status WifiUdp::SetGateway(const hal::UdpEndpoint& gateway) {
  if (gateway.port == 0) return Status(StatusCode::kInvalidArgument, "udp: gateway port 0");
  gateway_ = gateway;
  has_gateway_ = true;
  return Status::Ok();
}

Status WifiUdp::Send(const uint8_t* data, size_t len) {
  if (len > hal::kMaxDatagramBytes) return Status(StatusCode::kInvalidArgument, "udp: datagram longer than kMaxDatagramBytes");
  if (!has_gateway_) return Status(StatusCode::kFailedPrecondition, "udp: no gateway");
  if (!link_up_.load() || sock_ < 0) return Status(StatusCode::kUnavailable, "udp: Wi-Fi link down");
  const sockaddr_in to = ToSockaddr(gateway_);
  const ssize_t n = sendto(sock_, data, len, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  if (n != static_cast<ssize_t>(len)) return Status(StatusCode::kUnavailable, "udp: sendto failed (queue full?)");
  return Status::Ok();
}

Result<size_t> WifiUdp::Receive(uint8_t* out, size_t capacity) {
  if (sock_ < 0) return size_t{0};
  for (;;) {
    sockaddr_in from = {};
    socklen_t from_len = sizeof from;
    const ssize_t n = recvfrom(sock_, rx_.data(), rx_.size(), MSG_DONTWAIT,
                               reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n < 0) return size_t{0};  // EWOULDBLOCK: nothing pending (other errors: nothing usable)
    const hal::UdpEndpoint src = [&] {
      hal::UdpEndpoint e;
      std::memcpy(e.ipv4, &from.sin_addr.s_addr, 4);
      e.port = ntohs(from.sin_port);
      return e;
    }();
    if (!has_gateway_ || !(src == gateway_)) continue;  // not from the gateway: drop
    const size_t len = static_cast<size_t>(n);
    if (len > capacity || len > hal::kMaxDatagramBytes) {
      return Status(StatusCode::kResourceExhausted, "udp: datagram longer than the buffer, dropped");
    }
    std::memcpy(out, rx_.data(), len);
    return len;
  }
}

}  // namespace uwb::esp32
