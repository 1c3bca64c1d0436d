# daemon/configpush: site configuration -> ConfigPush, TDMA planning, retransmission backoff, and the
# boards' own config check (firmware/app board_config) run on what the gateway would push.
find_package(nlohmann_json 3 REQUIRED)
add_library(uwbd_configpush STATIC tdma_plan.cpp site_config.cpp calibration_plan.cpp retry_backoff.cpp board_acceptance.cpp
            config_parts.cpp)
target_include_directories(uwbd_configpush PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_configpush PUBLIC uwb_core uwb_proto_cpp PRIVATE uwb_firmware_app nlohmann_json::nlohmann_json)
uwb_warnings(uwbd_configpush)

uwb_add_test(NAME uwbd_configpush_test SOURCES tdma_plan_test.cpp site_config_test.cpp retry_backoff_test.cpp
             config_parts_test.cpp
             calibration_plan_test.cpp
             LIBS uwbd_configpush uwb_firmware_app)
