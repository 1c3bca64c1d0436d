# daemon/mqtt: the MQTT publisher of uwbd (issue 16; docs/mqtt.md): topics and payloads, options from
# the settings, the libmosquitto client on its own thread, the Component.
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET GLOBAL libmosquitto)
find_package(nlohmann_json 3 REQUIRED)
add_library(uwbd_mqtt STATIC mqtt_payload.cpp mqtt_devices.cpp mqtt_device_ota.cpp mqtt_options.cpp mqtt_publisher.cpp mqtt_component.cpp)
target_include_directories(uwbd_mqtt PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_mqtt PUBLIC uwbd_app uwbd_store uwbd_ota uwbd_hub uwbd_metrics uwb_core PkgConfig::MOSQUITTO
                      nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads)
uwb_warnings(uwbd_mqtt)

uwb_add_test(NAME uwbd_mqtt_test SOURCES mqtt_payload_test.cpp mqtt_options_test.cpp mqtt_devices_test.cpp mqtt_device_ota_test.cpp LIBS uwbd_mqtt)
# The publisher's socket behaviour (batched writes, the publish trace) against a fake MQTT listener
# in the test itself, no broker process (about 1 s).
uwb_add_test(NAME uwbd_mqtt_publisher_test SOURCES mqtt_publisher_test.cpp LIBS uwbd_mqtt)
