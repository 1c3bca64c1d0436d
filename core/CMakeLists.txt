# core/: positioning maths and device framing shared by firmware and gateway.
#
# Each module folder lists its sources with uwb_core_sources() and its tests with uwb_core_test().
# The same sources build twice:
#   uwb_core      host build, Scalar = double (gateway, tools, tests)
#   uwb_core_mcu  firmware-style build, Scalar = float, -fno-exceptions -fno-rtti, Eigen without malloc
set_property(GLOBAL PROPERTY UWB_CORE_SOURCES "")

function(uwb_core_sources)
  foreach(src ${ARGN})
    set_property(GLOBAL APPEND PROPERTY UWB_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${src})
  endforeach()
endfunction()

# uwb_core_test(name a_test.cpp ...): a GoogleTest binary against the host build of core.
function(uwb_core_test name)
  uwb_add_test(NAME ${name} SOURCES ${ARGN} LIBS uwb_core)
endfunction()

add_subdirectory(common)
add_subdirectory(time)
add_subdirectory(ranging)
add_subdirectory(geometry)
add_subdirectory(estimation)
add_subdirectory(protocol)
add_subdirectory(ota)
add_subdirectory(tdoa)

get_property(_core_sources GLOBAL PROPERTY UWB_CORE_SOURCES)

add_library(uwb_core STATIC ${_core_sources})
target_include_directories(uwb_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_core PUBLIC Eigen3::Eigen PkgConfig::SODIUM)
uwb_warnings(uwb_core)

add_library(uwb_core_mcu STATIC ${_core_sources})
target_include_directories(uwb_core_mcu PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_core_mcu PUBLIC Eigen3::Eigen PkgConfig::SODIUM)
target_compile_options(uwb_core_mcu PUBLIC ${UWB_MCU_FLAGS})
uwb_warnings(uwb_core_mcu)
