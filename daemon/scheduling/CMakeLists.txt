# daemon/scheduling: planning the radio side of a site (issue 12): the expected link budget and line
# of sight (site_rf), per-tag anchor sets, the TDMA slot plan with spatial reuse and adaptive rates,
# and anchor placement. Plain C++ over Eigen (no protobuf, no I/O): linked by uwbd, uwbsim and uwbctl.
add_library(uwb_scheduling STATIC site_rf.cpp anchor_set.cpp slot_plan.cpp anchor_planner.cpp)
target_include_directories(uwb_scheduling PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_scheduling PUBLIC uwb_core Eigen3::Eigen)
uwb_warnings(uwb_scheduling)

uwb_add_test(NAME uwb_scheduling_test
  SOURCES site_rf_test.cpp anchor_set_test.cpp slot_plan_test.cpp anchor_planner_test.cpp
  LIBS uwb_scheduling)
