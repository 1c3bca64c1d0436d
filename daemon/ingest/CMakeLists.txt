# daemon/ingest: UDP sockets with batched receive, per-source rate limiting, and the Gateway: the
# wiring of daemon/core (asio sockets and timers, gateway and store threads) with its uwbd component.
find_package(nlohmann_json 3 REQUIRED)

add_library(uwbd_ingest STATIC rate_limiter.cpp udp_socket.cpp)
target_include_directories(uwbd_ingest PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_ingest PUBLIC uwb_core)  # Status / Result in the public API
uwb_warnings(uwbd_ingest)

add_library(uwbd_gateway STATIC gateway.cpp gateway_component.cpp gateway_ota_control.cpp)
target_include_directories(uwbd_gateway PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_gateway
  PUBLIC uwbd_gateway_core uwbd_firmware uwbd_ota uwbd_ingest uwbd_devices uwbd_estimation uwbd_configpush uwbd_store uwbd_hub uwbd_metrics uwbd_http
         uwb_core uwb_proto_cpp Boost::headers Threads::Threads
  PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json)
uwb_warnings(uwbd_gateway)

uwb_add_test(NAME uwbd_ingest_test SOURCES rate_limiter_test.cpp udp_socket_test.cpp LIBS uwbd_ingest)
