# firmware/mcu: the portable firmware on a Cortex-M4F (docs/mcu.md). The images are a separate
# cross build (image/, cmake/arm-none-eabi.cmake); this file registers the ctests (label `mcu`) that
# build them and run them under qemu:
#   mcu_build         deploy/build-mcu.sh into <build>/mcu (fails when the toolchain is missing)
#   mcu_size_report   flash/RAM of the tag image against the budget, by module, and the heap check
#   mcu_core_tests    core ranging/estimation/time unit tests on qemu
#   mcu_tag_exchange  tag (TagApp + EKF) and scripted anchors on qemu; EKF instruction count
if(NOT UWB_BUILD_TESTS)
  return()
endif()
set(_mcu_build ${CMAKE_BINARY_DIR}/mcu)
add_test(NAME mcu_build COMMAND ${CMAKE_SOURCE_DIR}/deploy/build-mcu.sh ${_mcu_build})
set_tests_properties(mcu_build PROPERTIES FIXTURES_SETUP mcu_images LABELS mcu TIMEOUT 900 PROCESSORS 2)

add_test(NAME mcu_size_report
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/size_report.py --elf ${_mcu_build}/testing/mcu_tag_exchange.elf
          --flash-kib 256 --ram-kib 64 --archive firmware/drivers=${_mcu_build}/libuwb_mcu_drivers.a)
foreach(_image mcu_core_tests mcu_tag_exchange)
  add_test(NAME ${_image} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-qemu.sh ${_mcu_build}/testing/${_image}.elf)
endforeach()
set_tests_properties(mcu_size_report mcu_core_tests mcu_tag_exchange PROPERTIES
  FIXTURES_REQUIRED mcu_images LABELS mcu TIMEOUT 120)
