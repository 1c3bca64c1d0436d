# daemon/metrics: the metrics registry and its Prometheus text rendering.
add_library(uwbd_metrics STATIC metrics_registry.cpp process_metrics.cpp)
target_include_directories(uwbd_metrics PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_metrics PUBLIC Threads::Threads)
uwb_warnings(uwbd_metrics)

uwb_add_test(NAME uwbd_metrics_test SOURCES metrics_registry_test.cpp LIBS uwbd_metrics)
