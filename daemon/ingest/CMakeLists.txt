# daemon/ingest: UDP sockets with batched receive, per-source rate limiting, and the Gateway core
# (sessions, enrollment, estimation, config push) that the uwbd component runs.
add_library(uwbd_ingest STATIC rate_limiter.cpp udp_socket.cpp)
target_include_directories(uwbd_ingest PUBLIC ${CMAKE_SOURCE_DIR})
uwb_warnings(uwbd_ingest)

uwb_add_test(NAME uwbd_ingest_test SOURCES rate_limiter_test.cpp LIBS uwbd_ingest)
