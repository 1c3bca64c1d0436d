# daemon/omlox: omlox-compatible location output (issue 16; docs/omlox.md): Location objects, the REST
# routes /v2/providers/... and the omlox WebSocket /v2/ws/socket. The ApiComponent registers it.
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED)
add_library(uwbd_omlox STATIC omlox_location.cpp omlox_service.cpp omlox_hub_client.cpp omlox_hub_push.cpp
            omlox_hub_component.cpp)
target_include_directories(uwbd_omlox PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_omlox PUBLIC uwbd_api_core uwbd_http uwbd_hub uwbd_mqtt nlohmann_json::nlohmann_json
                      Boost::headers OpenSSL::SSL Threads::Threads)
uwb_warnings(uwbd_omlox)

uwb_add_test(NAME uwbd_omlox_test SOURCES omlox_location_test.cpp LIBS uwbd_omlox)
# The push to an external omlox hub against a fake hub on loopback (tests/support/fake_omlox_hub.h); about 3 s.
uwb_add_test(NAME uwbd_omlox_hub_test SOURCES omlox_hub_push_test.cpp LIBS uwbd_omlox)
