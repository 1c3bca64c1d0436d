#include "serial_console.h"

#include <array>
#include <cstdio>
#include <cstring>

#include "driver/uart.h"
#include "driver/uart_vfs.h"
#include "esp_log.h"
#include "esp_system.h"
#include "firmware/app/gateway_session.h"
#include "freertos/FreeRTOS.h"
#include "freertos/semphr.h"
#include "freertos/task.h"
#include "provisioning_store.h"
#include "wifi_udp.h"

namespace uwb::esp32 {
namespace {

constexpr uart_port_t kUart = UART_NUM_0;
constexpr const char* kTag = "uwb_console";

ProvisioningConsole g_console;
PublicKey g_board_key{};  // the console task's copy of g_status.key
StaticSemaphore_t g_lock_buf;
SemaphoreHandle_t g_lock = nullptr;
struct ConsoleStatus {
  std::array<char, 160> radio{};
  bool has_key = false;
  PublicKey key{};
  int slot = -1;
  const WifiUdp* udp = nullptr;
};
ConsoleStatus g_status;

StaticTask_t g_task_buf;
// Bytes (ESP-IDF). Was 4096; raised (not measured on hardware) because handling a line now copies a
// ProvisioningRecord and builds 384-byte replies on this stack, below newlib's vsnprintf.
StackType_t g_task_stack[6144];

void WriteLine(const char* text) {
  uart_write_bytes(kUart, text, std::strlen(text));
  uart_write_bytes(kUart, "\r\n", 2);
}

void Info(bool framed) {
  ConsoleStatus st;
  xSemaphoreTake(g_lock, portMAX_DELAY);
  st = g_status;
  xSemaphoreGive(g_lock);
  ConsoleReply r;
  const KeyFingerprint fp = FingerprintOf(st.key);
  std::snprintf(r.text.data(), r.text.size(), "ok firmware=%s slot=%d radio=%s board_key=%s wifi=%s",
                kFirmwareVersion, st.slot, st.radio[0] != '\0' ? st.radio.data() : "starting",
                st.has_key ? fp.data() : "none", st.udp != nullptr && st.udp->link_up() ? "up" : "down");
  SealConsoleReply(&r, framed);
  WriteLine(r.text.data());
}

void HandleLine(const char* line, size_t len) {
  const ConsoleFrame f = ParseConsoleFrame(line, len);
  if (f.crc_ok && f.body_len == 4 && std::memcmp(f.body, "info", 4) == 0) {
    Info(f.framed);
    return;
  }
  // show's board_key= from what the firmware task published.
  xSemaphoreTake(g_lock, portMAX_DELAY);
  g_board_key = g_status.key;
  g_console.board_key = g_status.has_key ? &g_board_key : nullptr;
  xSemaphoreGive(g_lock);
  const ConsoleReply r = HandleProvisioningLine(line, len, &g_console);
  if (r.action == ConsoleAction::kSave) {
    const esp_err_t err = SaveProvisioning(g_console.staged);
    if (err != ESP_OK) {
      ConsoleReply e;
      std::snprintf(e.text.data(), e.text.size(), "error save: NVS write failed (%s)", esp_err_to_name(err));
      SealConsoleReply(&e, f.framed);
      WriteLine(e.text.data());
      return;
    }
    CommitSaved(&g_console);
  }
  WriteLine(r.text.data());
  if (r.action == ConsoleAction::kReboot) {
    uart_wait_tx_done(kUart, pdMS_TO_TICKS(100));
    esp_restart();
  }
}

void ConsoleTask(void*) {
  char line[kMaxConsoleLineBytes + 1];
  size_t len = 0;
  bool overflow = false;
  for (;;) {
    uint8_t c = 0;
    if (uart_read_bytes(kUart, &c, 1, portMAX_DELAY) != 1) continue;
    if (c == '\r' || c == '\n') {
      uart_write_bytes(kUart, "\r\n", 2);
      if (overflow) {
        WriteLine("error command: line too long");
      } else if (len > 0) {
        HandleLine(line, len);
      }
      len = 0;
      overflow = false;
      continue;
    }
    uart_write_bytes(kUart, &c, 1);  // echo for a person on a terminal
    if (len < kMaxConsoleLineBytes) {
      line[len++] = static_cast<char>(c);
    } else {
      overflow = true;
    }
  }
}

}  // namespace

void StartSerialConsole(const ProvisioningRecord& record) {
  g_console = MakeProvisioningConsole(record);
  g_lock = xSemaphoreCreateMutexStatic(&g_lock_buf);
  // The ROM console already runs UART0 at the console baud rate; the driver adds the RX buffer.
  if (!uart_is_driver_installed(kUart) && uart_driver_install(kUart, 512, 0, 0, nullptr, 0) != ESP_OK) {
    ESP_LOGE(kTag, "UART0 driver did not install: no provisioning console");
    return;
  }
  // stdout (ESP_LOG) through the same driver, so log lines and replies do not interleave mid-byte.
  uart_vfs_dev_use_driver(kUart);
  xTaskCreateStatic(&ConsoleTask, "uwb_console", sizeof g_task_stack / sizeof g_task_stack[0], nullptr, 2,
                    g_task_stack, &g_task_buf);
}

void PublishConsoleStatus(const char* radio_status, const PublicKey* board_key, int image_slot,
                          const WifiUdp* udp) {
  if (g_lock == nullptr) return;
  xSemaphoreTake(g_lock, portMAX_DELAY);
  std::snprintf(g_status.radio.data(), g_status.radio.size(), "%s", radio_status);
  g_status.has_key = board_key != nullptr;
  if (board_key != nullptr) g_status.key = *board_key;
  g_status.slot = image_slot;
  g_status.udp = udp;
  xSemaphoreGive(g_lock);
}

}  // namespace uwb::esp32
