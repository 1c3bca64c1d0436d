# uwb_window: the sliding-window robust estimator (window_estimator.h). Host-only (double, Eigen,
# fixed sizes): linked by uwbd (daemon/estimation) and uwbctl replay (sdk/uwbctl), needs only uwb_core.
add_library(uwb_window STATIC window_estimator.cpp window_settings.cpp window_tracker.cpp)
target_include_directories(uwb_window PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_window PUBLIC uwb_core)
uwb_warnings(uwb_window)

uwb_add_test(NAME uwb_window_test SOURCES window_estimator_test.cpp window_testutil.cpp LIBS uwb_window)
