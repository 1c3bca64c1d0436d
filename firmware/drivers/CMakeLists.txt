# firmware/drivers: chip drivers over the platform's bus interfaces. Portable, MCU rules.
#   uwb_dw3000      host build (tests, simulator with --radio dw3000)
#   uwb_dw3000_mcu  the same sources with UWB_MCU_FLAGS (checks the MCU rules in every CI build)
set(UWB_DW3000_SOURCES
  dw3000/dw3000_spi.cpp
  dw3000/dw3000_diagnostics.cpp
  dw3000/dw3000_bringup.cpp
  dw3000/dw3000_radio.cpp
)
add_library(uwb_dw3000 STATIC ${UWB_DW3000_SOURCES})
target_include_directories(uwb_dw3000 PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_dw3000 PUBLIC uwb_core uwb_hal)
uwb_warnings(uwb_dw3000)

add_library(uwb_dw3000_mcu STATIC ${UWB_DW3000_SOURCES})
target_include_directories(uwb_dw3000_mcu PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_dw3000_mcu PUBLIC uwb_core_mcu uwb_hal)
target_compile_options(uwb_dw3000_mcu PRIVATE ${UWB_MCU_FLAGS})
uwb_warnings(uwb_dw3000_mcu)

uwb_add_test(NAME dw3000_spi_test SOURCES dw3000/dw3000_spi_test.cpp LIBS uwb_dw3000)
