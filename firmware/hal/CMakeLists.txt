# firmware/hal: platform interfaces (headers only). Firmware-style code links uwb_hal.
add_library(uwb_hal INTERFACE)
target_include_directories(uwb_hal INTERFACE ${CMAKE_SOURCE_DIR})

# Every header compiled with the microcontroller flags.
add_library(uwb_hal_mcu_check OBJECT hal_headers_check.cpp)
target_include_directories(uwb_hal_mcu_check PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_options(uwb_hal_mcu_check PRIVATE ${UWB_MCU_FLAGS})
uwb_warnings(uwb_hal_mcu_check)
