# proto/: protocol buffer definitions and the libraries generated from them.
#
#   uwb_proto_nanopb  nanopb C structs of the device protocol (firmware side; fixed-size, no malloc,
#                     builds with the MCU flags). Headers: #include "uwb/v1/device.npb.h"
#   uwb_proto_cpp     protoc C++ classes of the device protocol (gateway side, links
#                     protobuf::libprotobuf). Headers: #include "uwb/v1/device.pb.h"
#
# Generated code goes to ${CMAKE_CURRENT_BINARY_DIR}/gen and is never committed. Both generators see
# the same import root (this folder), so a file's include path is its path below proto/.
#
# Later issues add API protos (gRPC, HTTP gateway annotations) with uwb_proto_cpp_library(); add extra
# import roots such as googleapis with IMPORT_DIRS, or globally through UWB_PROTO_IMPORT_DIRS.

set(UWB_PROTO_ROOT ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "Import root of the project's protos")
set(UWB_PROTO_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen CACHE INTERNAL "Generated proto code")
file(MAKE_DIRECTORY ${UWB_PROTO_GEN_DIR})

# Where google/api/annotations.proto lives on Debian (golang-github-grpc-ecosystem-grpc-gateway-dev);
# empty when the package is absent. Later API protos pass it to IMPORT_DIRS.
find_path(UWB_GOOGLEAPIS_DIR google/api/annotations.proto
  PATHS /usr/share/gocode/src/github.com/grpc-ecosystem/grpc-gateway/third_party/googleapis
        /usr/include /usr/share/googleapis
  NO_DEFAULT_PATH)

find_program(UWB_PROTOC_GEN_NANOPB protoc-gen-nanopb REQUIRED)

# Protos of the device protocol (nanopb and C++).
set(UWB_DEVICE_PROTOS uwb/v1/device.proto)

# uwb_proto_cpp_library(<target> PROTOS rel/path.proto ... [IMPORT_DIRS dir ...] [LIBS lib ...])
# A static library of protoc C++ classes for PROTOS (paths relative to proto/). Extra protoc plugins
# (gRPC) can be run by the caller with protobuf_generate(TARGET <target> ...) on the same target.
function(uwb_proto_cpp_library target)
  cmake_parse_arguments(P "" "" "PROTOS;IMPORT_DIRS;LIBS" ${ARGN})
  set(_abs "")
  foreach(p ${P_PROTOS})
    list(APPEND _abs ${UWB_PROTO_ROOT}/${p})
  endforeach()
  add_library(${target} STATIC)
  protobuf_generate(TARGET ${target} LANGUAGE cpp PROTOS ${_abs}
    IMPORT_DIRS ${UWB_PROTO_ROOT} ${P_IMPORT_DIRS} ${UWB_PROTO_IMPORT_DIRS}
    PROTOC_OUT_DIR ${UWB_PROTO_GEN_DIR})
  # SYSTEM: generated code is not ours to warning-police; our code including it stays -Werror clean.
  target_include_directories(${target} SYSTEM PUBLIC ${UWB_PROTO_GEN_DIR})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf ${P_LIBS})
endfunction()

# uwb_proto_nanopb_library(<target> PROTOS rel/path.proto ...)
# A static C library of nanopb structs; each proto's limits come from the .options file beside it.
function(uwb_proto_nanopb_library target)
  cmake_parse_arguments(P "" "" "PROTOS" ${ARGN})
  set(_srcs "")
  foreach(p ${P_PROTOS})
    string(REGEX REPLACE "\\.proto$" "" _stem ${p})
    set(_c ${UWB_PROTO_GEN_DIR}/${_stem}.npb.c)
    set(_h ${UWB_PROTO_GEN_DIR}/${_stem}.npb.h)
    set(_deps ${UWB_PROTO_ROOT}/${p})
    if(EXISTS ${UWB_PROTO_ROOT}/${_stem}.options)
      list(APPEND _deps ${UWB_PROTO_ROOT}/${_stem}.options)
    endif()
    add_custom_command(
      OUTPUT ${_c} ${_h}
      COMMAND protobuf::protoc
        --plugin=protoc-gen-nanopb=${UWB_PROTOC_GEN_NANOPB}
        -I${UWB_PROTO_ROOT}
        --nanopb_out=${UWB_PROTO_GEN_DIR}
        --nanopb_opt=--extension=.npb
        --nanopb_opt=-I${UWB_PROTO_ROOT}
        ${p}
      WORKING_DIRECTORY ${UWB_PROTO_ROOT}
      DEPENDS ${_deps} ${UWB_PROTOC_GEN_NANOPB}
      COMMENT "nanopb: ${p}"
      VERBATIM)
    list(APPEND _srcs ${_c} ${_h})
  endforeach()
  add_library(${target} STATIC ${_srcs})
  target_include_directories(${target} SYSTEM PUBLIC ${UWB_PROTO_GEN_DIR})
  target_link_libraries(${target} PUBLIC nanopb::protobuf-nanopb-static)
  # pb.h and friends: /usr/include (Debian libnanopb-dev). Compiled like firmware code: warnings on,
  # no exceptions (the C-compatible part of UWB_MCU_FLAGS); C++ users build with UWB_MCU_FLAGS.
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -fno-exceptions)
  if(UWB_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

uwb_proto_nanopb_library(uwb_proto_nanopb PROTOS ${UWB_DEVICE_PROTOS})
uwb_proto_cpp_library(uwb_proto_cpp PROTOS ${UWB_DEVICE_PROTOS})

# The generated headers and nanopb used from C++ with the firmware flags.
add_library(uwb_proto_nanopb_mcu_check OBJECT nanopb_mcu_check.cpp)
target_link_libraries(uwb_proto_nanopb_mcu_check PRIVATE uwb_proto_nanopb)
target_compile_options(uwb_proto_nanopb_mcu_check PRIVATE ${UWB_MCU_FLAGS})
uwb_warnings(uwb_proto_nanopb_mcu_check)

# ---- Public API (issue 5): uwb_proto_api ----
# C++ messages + gRPC stubs of proto/uwb/v1/{common,sites,anchors,devices,positions,config,tokens}.proto
# (package uwb.v1.api, headers "uwb/v1/anchors.pb.h", "uwb/v1/anchors.grpc.pb.h"), the googleapis
# http annotations they use (compiled in, so the REST mapping can read google.api.http at run time),
# and the OpenAPI description ${UWB_PROTO_GEN_DIR}/uwb_api.swagger.json (protoc-gen-swagger).
find_package(gRPC CONFIG REQUIRED)
find_program(UWB_PROTOC_GEN_SWAGGER protoc-gen-swagger REQUIRED)
if(NOT UWB_GOOGLEAPIS_DIR)
  message(FATAL_ERROR "google/api/annotations.proto not found (install golang-github-grpc-ecosystem-grpc-gateway-dev)")
endif()
set(UWB_API_PROTOS uwb/v1/common.proto uwb/v1/sites.proto uwb/v1/anchors.proto uwb/v1/devices.proto
    uwb/v1/positions.proto uwb/v1/config.proto uwb/v1/tokens.proto uwb/v1/calibration.proto uwb/v1/rollouts.proto
    uwb/v1/firmware.proto CACHE INTERNAL "API protos")
set(UWB_OPENAPI_JSON ${UWB_PROTO_GEN_DIR}/uwb_api.swagger.json CACHE INTERNAL "Generated OpenAPI description")
set(_api_srcs "")
set(_api_deps "")
foreach(p ${UWB_API_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" _stem ${p})
  list(APPEND _api_srcs ${UWB_PROTO_GEN_DIR}/${_stem}.pb.cc ${UWB_PROTO_GEN_DIR}/${_stem}.pb.h
       ${UWB_PROTO_GEN_DIR}/${_stem}.grpc.pb.cc ${UWB_PROTO_GEN_DIR}/${_stem}.grpc.pb.h)
  list(APPEND _api_deps ${UWB_PROTO_ROOT}/${p})
endforeach()
set(_gapi google/api/http.proto google/api/annotations.proto)
set(_gapi_srcs "")
foreach(p ${_gapi})
  string(REGEX REPLACE "\\.proto$" "" _stem ${p})
  list(APPEND _gapi_srcs ${UWB_PROTO_GEN_DIR}/${_stem}.pb.cc ${UWB_PROTO_GEN_DIR}/${_stem}.pb.h)
endforeach()
add_custom_command(
  OUTPUT ${_gapi_srcs}
  COMMAND protobuf::protoc -I${UWB_GOOGLEAPIS_DIR} --cpp_out=${UWB_PROTO_GEN_DIR} ${_gapi}
  WORKING_DIRECTORY ${UWB_GOOGLEAPIS_DIR}
  COMMENT "protoc: googleapis http annotations"
  VERBATIM)
add_custom_command(
  OUTPUT ${_api_srcs} ${UWB_OPENAPI_JSON}
  COMMAND protobuf::protoc -I${UWB_PROTO_ROOT} -I${UWB_GOOGLEAPIS_DIR}
    --cpp_out=${UWB_PROTO_GEN_DIR}
    --grpc_out=${UWB_PROTO_GEN_DIR} --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    --swagger_out=allow_merge=true,merge_file_name=uwb_api:${UWB_PROTO_GEN_DIR}
    --plugin=protoc-gen-swagger=${UWB_PROTOC_GEN_SWAGGER}
    ${UWB_API_PROTOS}
  WORKING_DIRECTORY ${UWB_PROTO_ROOT}
  DEPENDS ${_api_deps}
  COMMENT "protoc: API messages, gRPC stubs, OpenAPI"
  VERBATIM)
add_library(uwb_proto_api STATIC ${_api_srcs} ${_gapi_srcs} ${UWB_OPENAPI_JSON})
target_include_directories(uwb_proto_api SYSTEM PUBLIC $<BUILD_INTERFACE:${UWB_PROTO_GEN_DIR}>
                           $<INSTALL_INTERFACE:include>)
target_link_libraries(uwb_proto_api PUBLIC protobuf::libprotobuf gRPC::grpc++)
