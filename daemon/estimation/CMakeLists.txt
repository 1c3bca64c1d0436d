# daemon/estimation: the gateway's server-side tag estimation (the sliding-window estimator per tag,
# window/) and the cross-check of the tags' own estimates.
add_subdirectory(window)

add_library(uwbd_estimation STATIC cross_check.cpp server_estimator.cpp)
target_include_directories(uwbd_estimation PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_estimation PUBLIC uwb_core uwb_window uwbd_hub)
uwb_warnings(uwbd_estimation)

uwb_add_test(NAME uwbd_estimation_test
             SOURCES cross_check_test.cpp server_estimator_test.cpp window/window_testutil.cpp
             LIBS uwbd_estimation)
