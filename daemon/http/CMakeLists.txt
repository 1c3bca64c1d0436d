# daemon/http: the asynchronous HTTP/1.1 (and HTTPS) server (Boost.Beast) and its route table.
add_library(uwbd_http STATIC http_router.cpp http_server.cpp log_rate_limiter.cpp static_files.cpp)
target_include_directories(uwbd_http PUBLIC ${CMAKE_SOURCE_DIR})
find_package(OpenSSL REQUIRED)
# uwb_core: Status / Result (core/common/status.h) in the public API.
target_link_libraries(uwbd_http PUBLIC uwb_core Boost::headers OpenSSL::SSL Threads::Threads PRIVATE spdlog::spdlog)
uwb_warnings(uwbd_http)

uwb_add_test(NAME uwbd_http_test SOURCES http_server_test.cpp log_rate_limiter_test.cpp LIBS uwbd_http)
uwb_add_test(NAME uwbd_static_files_test SOURCES static_files_test.cpp LIBS uwbd_http)
