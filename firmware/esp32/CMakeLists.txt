# The ESP32 board firmware: an ESP-IDF v5.x project (idf.py). docs/hardware.md: wiring, building,
# flashing, first boot, provisioning.
#
#   components/uwb_portable  the portable firmware, referenced in place from the repository: core/
#                            (float Scalar), firmware/app, firmware/drivers/dw3000, the nanopb code of
#                            proto/uwb/v1/device.proto (generated at build time) and nanopb's runtime
#   main/                    the ESP32 HAL (SpiBus, RadioPins, Clock, Storage, Flash, Udp, Io,
#                            BleTransport), the provisioning console and app_main
cmake_minimum_required(VERSION 3.16)
include($ENV{IDF_PATH}/tools/cmake/project.cmake)
project(uwb_board)
