# daemon/api: uwbd's public API (issue 5): gRPC services, REST/JSON + WebSocket mapping derived from
# the google.api.http annotations, OpenAPI served at /openapi.json, bearer-token access control.
find_package(gRPC CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# Board ids in the JSON mapping ("0x" + 16 hex digits; board_id.h); also used by uwbctl.
add_library(uwb_board_id STATIC board_id.cpp)
target_include_directories(uwb_board_id PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_board_id PUBLIC uwb_proto_api PRIVATE nlohmann_json::nlohmann_json)
uwb_warnings(uwb_board_id)

# The generated OpenAPI description, embedded at build time.
set(_openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/openapi_json.cpp)
add_custom_command(
  OUTPUT ${_openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${UWB_OPENAPI_JSON} -DOUT=${_openapi_cpp} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_openapi.cmake
  DEPENDS ${UWB_OPENAPI_JSON} ${CMAKE_CURRENT_SOURCE_DIR}/embed_openapi.cmake uwb_proto_api
  COMMENT "embed OpenAPI description"
  VERBATIM)

# Token and REST-binding pieces that need no gRPC server (unit-testable).
add_library(uwbd_api_core STATIC token_auth.cpp token_use.cpp rest_binding.cpp json_keys.cpp store_runner.cpp
  site_layout_convert.cpp)
target_include_directories(uwbd_api_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_api_core PUBLIC uwb_proto_api uwb_board_id uwbd_store uwbd_http PkgConfig::SODIUM Threads::Threads
  PRIVATE spdlog::spdlog)
uwb_warnings(uwbd_api_core)

add_library(uwbd_api STATIC
  api_status.cpp authorize.cpp survey_services.cpp fleet_services.cpp positions_service.cpp
  tokens_service.cpp calibration_service.cpp rollout_service.cpp rollout_convert.cpp device_ota_convert.cpp firmware_service.cpp
  firmware_upload_route.cpp rest_gateway.cpp ws_stream.cpp api_component.cpp ${_openapi_cpp})
target_include_directories(uwbd_api PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_api
  PUBLIC uwbd_api_core uwbd_firmware uwbd_hub uwbd_ota uwbd_devices uwbd_configpush uwbd_gateway_core uwbd_app uwbd_omlox gRPC::grpc++ gRPC::grpc++_reflection
  PRIVATE spdlog::spdlog)
uwb_warnings(uwbd_api)

uwb_add_test(NAME uwbd_api_test SOURCES token_auth_test.cpp rest_binding_test.cpp LIBS uwbd_api_core)
# Issue 10: tokens' last use, batched; real services on an in-process gRPC channel, real SQLite.
uwb_add_test(NAME uwbd_api_token_use_test SOURCES token_use_test.cpp LIBS uwbd_api)
uwb_add_test(NAME uwbd_api_rest_async_test SOURCES rest_async_test.cpp LIBS uwbd_api)
# Issue 14: the rollout service over gRPC and REST, a real engine and SQLite store on its thread.
uwb_add_test(NAME uwbd_api_rollout_test SOURCES rollout_service_test.cpp LIBS uwbd_api)
