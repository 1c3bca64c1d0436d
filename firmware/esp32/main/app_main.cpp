// app_main: the ESP32 platform around the portable firmware. It creates the HAL objects
// (Kconfig.projbuild pins), brings the DW3000 up, builds the same uwb::Board that uwbsim runs and
// drives it from one FreeRTOS task (the "firmware task", the hal's one execution context), woken
// by task notifications: the IRQ GPIO ISR, the esp_timer callback and the BLE host task.
// Everything else (ranging, sessions, configs) is the portable code's.
#include <cinttypes>
#include <cstring>

#include "board_io.h"
#include "bringup_report.h"
#include "core/protocol/protocol_init.h"
#include "esp32_clock.h"
#include "esp32_radio_pins.h"
#include "esp32_spi_bus.h"
#include "esp_log.h"
#include "esp_mac.h"
#include "firmware/app/board.h"
#include "firmware/app/provisioning.h"
#include "firmware/drivers/dw3000/dw3000_radio.h"
#include "firmware_events.h"
#include "freertos/FreeRTOS.h"
#include "freertos/task.h"
#include "nimble_ble.h"
#include "nvs_flash.h"
#include "nvs_storage.h"
#include "ota_flash.h"
#include "ota_health.h"
#include "provisioning_store.h"
#include "sdkconfig.h"
#include "serial_console.h"
#include "wifi_udp.h"

namespace uwb::esp32 {
namespace {

constexpr const char* kTag = "uwb";
constexpr int64_t kWatchdogPeriodNs = 1'000'000'000;  // radio CheckAlive() period

ProvisioningRecord g_prov;
char g_ble_name[24];

StaticTask_t g_task_buf;
StackType_t g_task_stack[CONFIG_UWB_FIRMWARE_TASK_STACK];

// Blinks `code` forever (a start-up failure the board cannot recover from by itself).
[[noreturn]] void Halt(BoardIo& io, int code, const char* what) {
  ESP_LOGE(kTag, "halted: %s (blink code %d)", what, code);
  PublishConsoleStatus(what, nullptr, -1, nullptr);
  for (;;) io.BlinkCode(code);
}

// Bring-up with retries: the driver's Status names the failed step; the LEDs show its code.
void BringUpRadio(drivers::dw3000::Dw3000Radio& radio, BoardIo& io) {
  for (int attempt = 1;; ++attempt) {
    const Status s = radio.Init();
    if (s.ok()) {
      const auto& otp = radio.otp();
      ESP_LOGI(kTag, "radio up: DEV_ID 0x%08" PRIX32 ", part 0x%08" PRIX32 ", lot 0x%016" PRIX64
               ", XTAL trim %u (%s)", otp.dev_id, otp.part_id, otp.lot_id, otp.xtal_trim,
               otp.xtal_trim_from_otp ? "OTP" : "default, OTP empty");
      return;
    }
    const BlinkCode code = RadioBlinkCode(s);
    ESP_LOGE(kTag, "radio bring-up failed (attempt %d, blink code %d): %s: %s", attempt, int(code),
             StatusCodeName(s.code()), s.message());
    PublishConsoleStatus(s.message(), nullptr, -1, nullptr);
    for (int i = 0; i < 2; ++i) io.BlinkCode(code);  // ~5 s, then try again
  }
}

void FirmwareTask(void*) {
  const TaskHandle_t self = xTaskGetCurrentTaskHandle();
  static BoardIo io;
  io.Init(CONFIG_UWB_LED0_GPIO, CONFIG_UWB_LED1_GPIO, CONFIG_UWB_BUTTON0_GPIO);

  static Esp32SpiBus spi;
  SpiPins sp;
  sp.sclk = CONFIG_UWB_PIN_SCLK;
  sp.miso = CONFIG_UWB_PIN_MISO;
  sp.mosi = CONFIG_UWB_PIN_MOSI;
  sp.cs = CONFIG_UWB_PIN_CS;
  sp.slow_hz = CONFIG_UWB_SPI_SLOW_HZ;
  sp.fast_hz = CONFIG_UWB_SPI_FAST_HZ;
  if (const esp_err_t e = spi.Init(sp); e != ESP_OK) Halt(io, kBlinkPlatform, esp_err_to_name(e));
  static Esp32RadioPins pins;
  RadioPinConfig pc;
  pc.reset = CONFIG_UWB_PIN_RST;
  pc.irq = CONFIG_UWB_PIN_IRQ;
  pc.wakeup = CONFIG_UWB_PIN_WAKEUP;
  if (const esp_err_t e = pins.Init(pc, self); e != ESP_OK) Halt(io, kBlinkPlatform, esp_err_to_name(e));
  static Esp32Clock clock;
  if (const esp_err_t e = clock.Init(self); e != ESP_OK) Halt(io, kBlinkPlatform, esp_err_to_name(e));
  static NvsStorage storage;
  if (const esp_err_t e = storage.Init(); e != ESP_OK) Halt(io, kBlinkPlatform, esp_err_to_name(e));
  static OtaFlash flash;
  const bool has_flash = flash.Init();
  if (!has_flash) ESP_LOGW(kTag, "partition table without ota_0/ota_1: no OTA");
  if (!ProtocolInit().ok()) Halt(io, kBlinkPlatform, "libsodium did not initialise");

  static WifiUdp udp;
  const bool has_wifi = g_prov.wifi_ssid[0] != '\0';
  if (has_wifi) {
    if (const esp_err_t e = udp.Start(g_prov.wifi_ssid.data(), g_prov.wifi_password.data()); e != ESP_OK) {
      Halt(io, kBlinkPlatform, esp_err_to_name(e));
    }
  } else {
    ESP_LOGW(kTag, "no Wi-Fi provisioned: offline (no gateway)");
  }
#if CONFIG_UWB_BLE_CONFIG_SERVICE
  static NimbleBle ble(self, g_ble_name);
#endif

  drivers::dw3000::Dw3000Options ro;
  ro.tx_antenna_delay = g_prov.board.tx_antenna_delay_ticks;
  ro.rx_antenna_delay = g_prov.board.rx_antenna_delay_ticks;
  static drivers::dw3000::Dw3000Radio radio(spi, pins, ro);
  BringUpRadio(radio, io);

  BoardPlatform hw;
  hw.radio = &radio;
  hw.clock = &clock;
  hw.storage = &storage;
  hw.udp = has_wifi ? &udp : nullptr;
  hw.io = &io;
  hw.flash = has_flash ? &flash : nullptr;
#if CONFIG_UWB_BLE_CONFIG_SERVICE
  hw.ble = &ble;
#endif
  static Board board(hw, g_prov.board);
  if (const Status s = board.Boot(); !s.ok()) {
    OtaHealthCheckHook(false, "Board::Boot() failed");
    Halt(io, kBlinkBoardBoot, s.message());
  }
  // INTERIM health verdict until issue 14 defines the OTA health check (ota_health.h).
  OtaHealthCheckHook(true, "interim check: radio up and Board::Boot() ok");
  ESP_LOGI(kTag, "board %016" PRIx64 " running as %s, image slot %d", g_prov.board.device_id,
           g_prov.board.is_anchor ? "anchor" : "tag", board.image_slot());
  PublishConsoleStatus("ok", board.session().has_identity() ? &board.session().public_key() : nullptr,
                       board.image_slot(), has_wifi ? &udp : nullptr);
  pins.RearmIrq();

  bool poll_mode = false;  // the IRQ line is stuck: serve the radio by polling (Dw3000Radio::Poll)
  int64_t next_watchdog = clock.NowNs() + kWatchdogPeriodNs;
  for (;;) {
    uint32_t bits = 0;
    xTaskNotifyWait(0, UINT32_MAX, &bits, poll_mode ? 1 : pdMS_TO_TICKS(100));
    if ((bits & kEventRadioIrq) != 0) {
      radio.OnIrq();
      if (!radio.health().ok() && pins.IrqLevel()) {
        poll_mode = true;  // stays masked
        ESP_LOGE(kTag, "radio IRQ stuck high, polling instead: %s", radio.health().message());
      } else {
        pins.RearmIrq();
      }
    }
    if (poll_mode) radio.Poll();
#if CONFIG_UWB_BLE_CONFIG_SERVICE
    if ((bits & kEventBle) != 0) ble.Service();
#endif
    clock.DispatchIfDue();
    if (clock.NowNs() >= next_watchdog) {
      next_watchdog = clock.NowNs() + kWatchdogPeriodNs;
      if (const Status s = radio.CheckAlive(); !s.ok()) {
        ESP_LOGE(kTag, "radio lost (%s): bring-up again", s.message());
        pins.MaskIrq();
        poll_mode = false;
        BringUpRadio(radio, io);
        if (const Status b = board.Boot(); !b.ok()) Halt(io, kBlinkBoardBoot, b.message());
        pins.RearmIrq();
      }
    }
  }
}

}  // namespace
}  // namespace uwb::esp32

extern "C" void app_main(void) {
  using namespace uwb::esp32;
  esp_err_t err = nvs_flash_init();
  if (err == ESP_ERR_NVS_NO_FREE_PAGES || err == ESP_ERR_NVS_NEW_VERSION_FOUND) {
    ESP_LOGW(kTag, "NVS partition unusable (%s): erasing it", esp_err_to_name(err));
    nvs_flash_erase();
    err = nvs_flash_init();
  }
  ESP_ERROR_CHECK(err);

  err = LoadProvisioning(&g_prov);
  if (err != ESP_OK) {
    // Factory-new (or unreadable): defaults, with the eFuse MAC as the device id.
    g_prov = uwb::ProvisioningRecord{};
    uint8_t mac[6] = {};
    esp_efuse_mac_get_default(mac);
    for (uint8_t b : mac) g_prov.board.device_id = g_prov.board.device_id << 8 | b;
    ESP_LOGW(kTag, "not provisioned (%s): a tag with device id %016" PRIx64 ", no gateway; provision it "
             "on this console (docs/hardware.md)", esp_err_to_name(err), g_prov.board.device_id);
  }
  std::snprintf(g_ble_name, sizeof g_ble_name, "uwb-%04x", unsigned(g_prov.board.device_id & 0xFFFF));
  StartSerialConsole(g_prov);
  xTaskCreateStaticPinnedToCore(&FirmwareTask, "uwb_firmware", CONFIG_UWB_FIRMWARE_TASK_STACK, nullptr,
                                CONFIG_UWB_FIRMWARE_TASK_PRIORITY, g_task_stack, &g_task_buf,
                                CONFIG_UWB_FIRMWARE_TASK_CORE);
}
