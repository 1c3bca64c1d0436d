# uwb_portable: the portable firmware as one ESP-IDF component. Nothing is copied: the sources are
# the repository's own, listed by the module CMakeLists.txt files that list them for the host and
# MCU builds.
#
# Needs, besides ESP-IDF:
#   - protoc and protoc-gen-nanopb on PATH (Debian: protobuf-compiler, nanopb) or
#     ${UWB_NANOPB_DIR}/generator/protoc-gen-nanopb;
#   - nanopb's runtime sources (pb_common.c, pb_encode.c, pb_decode.c) of the same version as the
#     generator (0.4.7 on Debian 12): UWB_NANOPB_DIR (cmake -D or the environment) = a nanopb
#     checkout, e.g. `git clone -b 0.4.7 https://github.com/nanopb/nanopb`;
#   - Eigen and libsodium: ESP-IDF component manager packages espressif/eigen and
#     espressif/libsodium (idf_component.yml beside this file; idf.py fetches them).
get_filename_component(UWB_ROOT "${CMAKE_CURRENT_LIST_DIR}/../../../.." ABSOLUTE)

# core/: each module's sources, from its own CMakeLists.txt (its test commands are defined as no-ops here).
set(UWB_PORTABLE_SOURCES "")
macro(uwb_core_sources)
  foreach(_src ${ARGN})
    list(APPEND UWB_PORTABLE_SOURCES "${_uwb_module_dir}/${_src}")
  endforeach()
endmacro()
macro(uwb_core_test)
endmacro()
macro(uwb_add_test)
endmacro()
set(UWB_BUILD_TESTS OFF)
foreach(_module common time ranging geometry estimation protocol ota)
  set(_uwb_module_dir "${UWB_ROOT}/core/${_module}")
  include("${_uwb_module_dir}/CMakeLists.txt")
endforeach()

# firmware/app (the Board and everything below it) and the DW3000 driver: the same lists as the
# host build (UWB_FIRMWARE_APP_SOURCES, UWB_DW3000_SOURCES), read from those files.
foreach(_pair "firmware/app:UWB_FIRMWARE_APP_SOURCES" "firmware/drivers:UWB_DW3000_SOURCES")
  string(REPLACE ":" ";" _pair "${_pair}")
  list(GET _pair 0 _dir)
  list(GET _pair 1 _var)
  file(READ "${UWB_ROOT}/${_dir}/CMakeLists.txt" _text)
  string(REGEX MATCH "set\\(${_var}[^)]*\\)" _set "${_text}")
  if(NOT _set)
    message(FATAL_ERROR "uwb_portable: no set(${_var} ...) in ${_dir}/CMakeLists.txt")
  endif()
  string(REGEX REPLACE "^set\\(${_var}|\\)$" "" _list "${_set}")
  string(REGEX REPLACE "[ \t\r\n]+" ";" _list "${_list}")
  foreach(_src ${_list})
    if(_src)
      list(APPEND UWB_PORTABLE_SOURCES "${UWB_ROOT}/${_dir}/${_src}")
    endif()
  endforeach()
endforeach()

idf_component_register(
  SRCS ${UWB_PORTABLE_SOURCES}
  INCLUDE_DIRS "${UWB_ROOT}"
  REQUIRES espressif__eigen espressif__libsodium)

# The firmware flags of every portable build (cmake/UwbWarnings.cmake: UWB_MCU_FLAGS), PUBLIC: the
# Scalar type and the Status layout depend on them, so main/ must see the same. Eigen takes its
# small temporaries from the stack (as in the Cortex-M proof, firmware/mcu/image).
include("${UWB_ROOT}/cmake/UwbWarnings.cmake")
target_compile_options(${COMPONENT_LIB} PUBLIC ${UWB_MCU_FLAGS}
  "$<$<COMPILE_LANGUAGE:CXX>:-DEIGEN_ALLOCA=__builtin_alloca>")
target_compile_options(${COMPONENT_LIB} PRIVATE -Wall -Wextra)

# nanopb: the device protocol's structs, generated from proto/ into the build directory.
if(NOT UWB_NANOPB_DIR)
  set(UWB_NANOPB_DIR "$ENV{UWB_NANOPB_DIR}")
endif()
if(NOT EXISTS "${UWB_NANOPB_DIR}/pb_decode.c")
  message(FATAL_ERROR "uwb_portable: set UWB_NANOPB_DIR to a nanopb checkout of the generator's "
          "version (git clone -b 0.4.7 https://github.com/nanopb/nanopb); got '${UWB_NANOPB_DIR}'")
endif()
find_program(UWB_PROTOC protoc REQUIRED)
find_program(UWB_PROTOC_GEN_NANOPB protoc-gen-nanopb HINTS "${UWB_NANOPB_DIR}/generator" REQUIRED)
set(_gen "${CMAKE_CURRENT_BINARY_DIR}/gen")
file(MAKE_DIRECTORY "${_gen}/uwb/v1")
add_custom_command(
  OUTPUT "${_gen}/uwb/v1/device.npb.c" "${_gen}/uwb/v1/device.npb.h"
  COMMAND ${UWB_PROTOC} --plugin=protoc-gen-nanopb=${UWB_PROTOC_GEN_NANOPB} -I${UWB_ROOT}/proto
    --nanopb_out=${_gen} --nanopb_opt=--extension=.npb --nanopb_opt=-I${UWB_ROOT}/proto
    uwb/v1/device.proto
  WORKING_DIRECTORY "${UWB_ROOT}/proto"
  DEPENDS "${UWB_ROOT}/proto/uwb/v1/device.proto" "${UWB_ROOT}/proto/uwb/v1/device.options"
  VERBATIM)
target_sources(${COMPONENT_LIB} PRIVATE "${_gen}/uwb/v1/device.npb.c" "${UWB_NANOPB_DIR}/pb_common.c"
  "${UWB_NANOPB_DIR}/pb_encode.c" "${UWB_NANOPB_DIR}/pb_decode.c")
target_include_directories(${COMPONENT_LIB} PUBLIC "${_gen}" "${UWB_NANOPB_DIR}")
