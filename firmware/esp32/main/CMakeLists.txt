# The ESP32 platform: the HAL implementations and app_main (firmware/esp32/CMakeLists.txt).
set(srcs app_main.cpp board_io.cpp bringup_report.cpp esp32_clock.cpp esp32_radio_pins.cpp
         esp32_spi_bus.cpp nvs_storage.cpp ota_flash.cpp ota_health.cpp provisioning_store.cpp
         serial_console.cpp wifi_udp.cpp)
if(CONFIG_UWB_BLE_CONFIG_SERVICE)
  list(APPEND srcs nimble_ble.cpp)  # needs the NimBLE host (BT_NIMBLE_ENABLED)
endif()
idf_component_register(
  SRCS ${srcs}
  INCLUDE_DIRS "."
  REQUIRES uwb_portable esp_driver_spi esp_driver_gpio esp_driver_uart esp_timer esp_event
           esp_netif esp_wifi lwip nvs_flash app_update esp_partition bt log)
