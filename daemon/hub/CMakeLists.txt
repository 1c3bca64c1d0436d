# daemon/hub: fan-out of position updates to bounded per-subscriber queues.
add_library(uwbd_hub STATIC position_hub.cpp)
target_include_directories(uwbd_hub PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_hub PUBLIC uwb_core uwbd_metrics Threads::Threads)
uwb_warnings(uwbd_hub)

uwb_add_test(NAME uwbd_hub_test SOURCES position_hub_test.cpp LIBS uwbd_hub)
