# daemon/calibration: the solvers of field calibration (issue 13): antenna delays from inter-anchor
# ranges and the survey, and anchor self-survey from inter-anchor ranges. Plain C++ over Eigen (no
# protobuf, no I/O); the calibration run (schedule, uplink, API) builds on it.
add_library(uwb_calibration STATIC
  range_pairs.cpp pair_graph.cpp range_network.cpp antenna_delay_solver.cpp self_survey.cpp survey_alignment.cpp
  tag_delay_solver.cpp)
target_include_directories(uwb_calibration PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_calibration PUBLIC uwb_core Eigen3::Eigen)
uwb_warnings(uwb_calibration)

# Synthetic inter-anchor ranges (true geometry, delays, power bias, noise) for the tests and the bench.
add_library(uwb_calibration_synth STATIC calibration_synth.cpp)
target_include_directories(uwb_calibration_synth PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_calibration_synth PUBLIC uwb_calibration)
uwb_warnings(uwb_calibration_synth)

uwb_add_test(NAME uwb_calibration_test
  SOURCES range_pairs_test.cpp antenna_delay_solver_test.cpp self_survey_test.cpp survey_alignment_test.cpp
          tag_delay_solver_test.cpp
  LIBS uwb_calibration_synth LABELS fast)
