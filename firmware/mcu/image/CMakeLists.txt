# firmware/mcu/image: the portable firmware cross-compiled for a Cortex-M4F (docs/mcu.md).
#
# A project of its own, configured with cmake/arm-none-eabi.cmake by deploy/build-mcu.sh (the host
# ctest mcu_build runs that). Builds, with -Os and the firmware flags (UWB_MCU_FLAGS: float Scalar,
# no exceptions, no RTTI, Eigen without malloc), one static library per module, so the map file
# names each module's archive:
#   uwb_mcu_core_<module>  core/<module> (sources from core/<module>/CMakeLists.txt itself)
#   uwb_mcu_app_tag        firmware/app, the tag role's sources (no session, no crypto: see below)
#   uwb_mcu_nanopb_msgs    the nanopb descriptors of proto/uwb/v1/device.proto (generated here)
#   uwb_mcu_platform       firmware/mcu/platform: startup, vector table, semihosting, heap guard
# and the images (each a .elf with a .map):
#   mcu_tag_exchange  the tag role (TagApp: TagRanging + EKF) against scripted anchors over an
#                     in-memory radio; the size report's image
#   mcu_core_tests    core ranging/estimation/time unit tests, the real *_test.cpp files
#
# Not linked: core/protocol (frame sealing, handshake, session keys: the libsodium seam) and
# firmware/app/gateway_session.cpp (its only user). There is no crypto backend for arm-none-eabi
# here; the images link without one. nanopb's runtime (pb_encode.c, pb_decode.c) is not packaged as
# sources or an ARM library in Debian, so nothing in the images encodes or decodes protobuf.
#
# The DW3000 driver joins with one line: list its sources in UWB_MCU_DRIVER_SOURCES below.
cmake_minimum_required(VERSION 3.25)
project(uwb_rtls_mcu LANGUAGES C CXX ASM)

get_filename_component(UWB_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../../.. ABSOLUTE)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
option(UWB_WERROR "Treat warnings as errors" ON)
include(${UWB_ROOT}/cmake/UwbWarnings.cmake)  # uwb_warnings(), UWB_MCU_FLAGS

# Firmware flags on every target of this project. -fno-threadsafe-statics: one execution context,
# no guard locks. Sections per function/object so --gc-sections keeps only what is reached.
add_compile_options(-Os -ffunction-sections -fdata-sections
  "$<$<COMPILE_LANGUAGE:CXX>:${UWB_MCU_FLAGS};-fno-threadsafe-statics>")
# GCC 12 at -Os warns maybe-uninitialized inside Eigen's moves of fixed-size arrays whose unused
# elements Eigen leaves uninitialised by design (e.g. SiteBounds{} in board_config.cpp); the host
# builds (-O1/-O2) do not see it. Off here only.
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wno-maybe-uninitialized>)
# Eigen puts small temporaries (decompositions' workspaces) on the stack with alloca when it knows
# one, as on the Linux host; picolibc's <alloca.h> is not seen by Eigen, so without this it would
# call aligned_malloc for every such temporary.
add_compile_definitions($<$<COMPILE_LANGUAGE:CXX>:EIGEN_ALLOCA=__builtin_alloca>)
include_directories(${UWB_ROOT})
include_directories(SYSTEM /usr/include/eigen3)

# nanopb's headers (Debian libnanopb-dev) live in /usr/include among the host's: expose them alone.
set(_pb_inc ${CMAKE_BINARY_DIR}/nanopb_include)
file(MAKE_DIRECTORY ${_pb_inc})
foreach(_h pb.h pb_common.h pb_encode.h pb_decode.h)
  file(CREATE_LINK /usr/include/${_h} ${_pb_inc}/${_h} SYMBOLIC)
endforeach()
set(UWB_PROTO_GEN_DIR ${CMAKE_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${UWB_PROTO_GEN_DIR}/uwb/v1)
include_directories(SYSTEM ${_pb_inc} ${UWB_PROTO_GEN_DIR})

# ---- core: each module's own source list (uwb_core_sources); its tests are host-only ----
set(UWB_BUILD_TESTS OFF)
function(uwb_core_sources)
  foreach(src ${ARGN})
    set_property(GLOBAL APPEND PROPERTY UWB_MCU_SOURCES_${UWB_MCU_MODULE} ${CMAKE_CURRENT_SOURCE_DIR}/${src})
  endforeach()
endfunction()
function(uwb_core_test)
endfunction()
function(uwb_add_test)
endfunction()
set(UWB_MCU_CORE_LIBS "")
foreach(UWB_MCU_MODULE common ranging geometry estimation tdoa)
  add_subdirectory(${UWB_ROOT}/core/${UWB_MCU_MODULE} core/${UWB_MCU_MODULE})
  get_property(_srcs GLOBAL PROPERTY UWB_MCU_SOURCES_${UWB_MCU_MODULE})
  add_library(uwb_mcu_core_${UWB_MCU_MODULE} STATIC ${_srcs})
  # A module may use the ones before it in this list (estimation -> geometry -> common).
  target_link_libraries(uwb_mcu_core_${UWB_MCU_MODULE} PUBLIC ${UWB_MCU_CORE_LIBS})
  uwb_warnings(uwb_mcu_core_${UWB_MCU_MODULE})
  list(APPEND UWB_MCU_CORE_LIBS uwb_mcu_core_${UWB_MCU_MODULE})
endforeach()

# ---- nanopb descriptors of the device protocol (the structs firmware/app uses) ----
find_program(UWB_PROTOC protoc REQUIRED)
find_program(UWB_PROTOC_GEN_NANOPB protoc-gen-nanopb REQUIRED)
add_custom_command(
  OUTPUT ${UWB_PROTO_GEN_DIR}/uwb/v1/device.npb.c ${UWB_PROTO_GEN_DIR}/uwb/v1/device.npb.h
  COMMAND ${UWB_PROTOC} --plugin=protoc-gen-nanopb=${UWB_PROTOC_GEN_NANOPB} -I${UWB_ROOT}/proto
    --nanopb_out=${UWB_PROTO_GEN_DIR} --nanopb_opt=--extension=.npb --nanopb_opt=-I${UWB_ROOT}/proto
    uwb/v1/device.proto
  WORKING_DIRECTORY ${UWB_ROOT}/proto
  DEPENDS ${UWB_ROOT}/proto/uwb/v1/device.proto ${UWB_ROOT}/proto/uwb/v1/device.options
  VERBATIM)
add_library(uwb_mcu_nanopb_msgs STATIC ${UWB_PROTO_GEN_DIR}/uwb/v1/device.npb.c)

# ---- firmware/app: what the tag role runs (TagApp and below), and the anchor's responder ----
set(_app ${UWB_ROOT}/firmware/app)
add_library(uwb_mcu_app_tag STATIC
  ${_app}/twr_frames.cpp ${_app}/anchor_responder.cpp ${_app}/tag_ranging.cpp ${_app}/tdma.cpp
  ${_app}/tag_schedule.cpp ${_app}/board_config.cpp ${_app}/tag_app.cpp
  ${UWB_PROTO_GEN_DIR}/uwb/v1/device.npb.h)
target_link_libraries(uwb_mcu_app_tag PUBLIC ${UWB_MCU_CORE_LIBS} uwb_mcu_nanopb_msgs)
uwb_warnings(uwb_mcu_app_tag)

# ---- firmware/drivers: add the DW3000 driver's .cpp files here (one line) ----
set(UWB_MCU_DRIVER_SOURCES
  ${UWB_ROOT}/firmware/drivers/dw3000/dw3000_spi.cpp
  ${UWB_ROOT}/firmware/drivers/dw3000/dw3000_diagnostics.cpp
  ${UWB_ROOT}/firmware/drivers/dw3000/dw3000_bringup.cpp
  ${UWB_ROOT}/firmware/drivers/dw3000/dw3000_radio.cpp
)
if(UWB_MCU_DRIVER_SOURCES)
  add_library(uwb_mcu_drivers STATIC ${UWB_MCU_DRIVER_SOURCES})
  target_link_libraries(uwb_mcu_drivers PUBLIC ${UWB_MCU_CORE_LIBS})
  uwb_warnings(uwb_mcu_drivers)
endif()

# ---- the bare-metal platform and the images ----
add_subdirectory(${UWB_ROOT}/firmware/mcu/platform platform)
add_subdirectory(${UWB_ROOT}/firmware/mcu/testing testing)
