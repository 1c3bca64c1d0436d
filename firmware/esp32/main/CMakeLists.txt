# The ESP32 platform: the HAL implementations and app_main (firmware/esp32/CMakeLists.txt).
idf_component_register(
  SRCS app_main.cpp board_io.cpp bringup_report.cpp esp32_clock.cpp esp32_radio_pins.cpp
       esp32_spi_bus.cpp nimble_ble.cpp nvs_storage.cpp ota_flash.cpp ota_health.cpp
       provisioning_store.cpp serial_console.cpp wifi_udp.cpp
  INCLUDE_DIRS "."
  REQUIRES uwb_portable esp_driver_spi esp_driver_gpio esp_driver_uart esp_timer esp_event
           esp_netif esp_wifi lwip nvs_flash app_update esp_partition bt log)
