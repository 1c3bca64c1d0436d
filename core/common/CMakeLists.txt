uwb_core_sources(status.cpp crc16.cpp)
uwb_core_test(core_common_test status_test.cpp crc16_test.cpp c_string_test.cpp)

# Status and Result are [[nodiscard]]: a dropped one must be a compile error under -Werror, on the
# host build and on the MCU build. Each check compiles compile_checks/status_nodiscard.cpp alone.
if(UWB_BUILD_TESTS)
  set(_nodiscard_src ${CMAKE_CURRENT_SOURCE_DIR}/compile_checks/status_nodiscard.cpp)
  set(_nodiscard_cmd ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -Wall -Werror -I${CMAKE_SOURCE_DIR})
  foreach(_variant host mcu)
    set(_extra "")
    if(_variant STREQUAL "mcu")
      set(_extra ${UWB_MCU_FLAGS})
    endif()
    add_test(NAME core_status_nodiscard_${_variant}_used COMMAND ${_nodiscard_cmd} ${_extra} ${_nodiscard_src})
    foreach(_what STATUS RESULT)
      add_test(NAME core_status_nodiscard_${_variant}_ignored_${_what}
               COMMAND ${_nodiscard_cmd} ${_extra} -DIGNORE_${_what} ${_nodiscard_src})
      # Passes only when the compiler rejects the file for the discarded value, not for any error.
      set_tests_properties(core_status_nodiscard_${_variant}_ignored_${_what} PROPERTIES
        PASS_REGULAR_EXPRESSION "error: ignoring return[^\n]*nodiscard")
    endforeach()
  endforeach()
endif()
