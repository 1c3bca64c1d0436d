# daemon/configpush: site configuration -> ConfigPush, TDMA planning, retransmission backoff.
find_package(nlohmann_json 3 REQUIRED)
add_library(uwbd_configpush STATIC tdma_plan.cpp site_config.cpp retry_backoff.cpp)
target_include_directories(uwbd_configpush PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_configpush PUBLIC uwb_core uwb_proto_cpp PRIVATE nlohmann_json::nlohmann_json)
uwb_warnings(uwbd_configpush)

uwb_add_test(NAME uwbd_configpush_test SOURCES tdma_plan_test.cpp site_config_test.cpp retry_backoff_test.cpp
             LIBS uwbd_configpush)
