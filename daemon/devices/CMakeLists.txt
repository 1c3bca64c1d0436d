# daemon/devices: device enrollment API surface (GatewayControl), short-address allocation, open session handshakes.
add_library(uwbd_devices STATIC short_address.cpp handshake_table.cpp)
target_include_directories(uwbd_devices PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_devices PUBLIC uwb_core uwbd_store)
uwb_warnings(uwbd_devices)

uwb_add_test(NAME uwbd_devices_test SOURCES short_address_test.cpp handshake_table_test.cpp LIBS uwbd_devices)
