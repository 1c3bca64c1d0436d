# firmware/sim: the host platform (simulated DW3000 medium, clock, storage, UDP, flash, BLE) and the
# scenario loader. Host-only (heap, std library, toml++); never linked into firmware-style targets.
find_package(tomlplusplus REQUIRED)

add_library(uwb_sim STATIC
  airtime.cpp
  device_clock.cpp
  event_queue.cpp
  propagation.cpp
  medium.cpp
  motion.cpp
  scenario.cpp
  sim_radio.cpp
  sim_clock.cpp
  sim_storage.cpp
  sim_flash.cpp
  sim_boot_loader.cpp
  sim_ble.cpp
  sim_udp.cpp
  world.cpp
)
target_include_directories(uwb_sim PUBLIC ${CMAKE_SOURCE_DIR})
# uwb_firmware_app: the boot loader's decision is the portable firmware's (boot_control.h).
target_link_libraries(uwb_sim PUBLIC uwb_core uwb_hal uwb_firmware_app Eigen3::Eigen tomlplusplus::tomlplusplus)
uwb_warnings(uwb_sim)

uwb_add_test(NAME firmware_sim_test
  SOURCES airtime_test.cpp device_clock_test.cpp medium_test.cpp motion_test.cpp propagation_test.cpp
          scenario_test.cpp world_test.cpp platform_test.cpp sim_boot_loader_test.cpp
  LIBS uwb_sim)
if(TARGET firmware_sim_test)
  target_compile_definitions(firmware_sim_test PRIVATE
    UWB_SIM_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenarios")
endif()
add_subdirectory(dw3000_model)
