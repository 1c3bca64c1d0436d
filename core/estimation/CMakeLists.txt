# core/estimation: see core/CMakeLists.txt for uwb_core_sources() and uwb_core_test().
uwb_core_sources(
  acquisition.cpp
  anchor_table.cpp
  bounded_acquisition.cpp
  epoch_quality.cpp
  filter_settings.cpp
  floor_prior.cpp
  motion_model.cpp
  nlos.cpp
  range_model.cpp
  tag_tracker.cpp
)

# Unit tests of the pieces (no multilateration needed).
uwb_core_test(core_estimation_unit_test
  anchor_table_test.cpp
  cv_ekf_test.cpp
  epoch_quality_test.cpp
  filter_settings_test.cpp
  floor_prior_test.cpp
  motion_model_test.cpp
  nlos_test.cpp
  range_gate_test.cpp
  range_model_test.cpp
)

# Tracker behaviour and scenarios on synthetic logs.
uwb_core_test(core_estimation_tracker_test
  synthetic_scenario_testutil.cpp
  tag_tracker_consistency_test.cpp
  tag_tracker_scenario_test.cpp
  tag_tracker_state_test.cpp
  tag_tracker_test.cpp
)

# Own executable: it replaces the global operator new/delete with a counter.
uwb_core_test(core_estimation_alloc_test
  synthetic_scenario_testutil.cpp
  tag_tracker_alloc_test.cpp
)

# The float / no-exceptions / no-RTTI build of the tracker, as on a board.
uwb_add_test(NAME core_estimation_float_test
  SOURCES synthetic_scenario_testutil.cpp tag_tracker_float_test.cpp
  LIBS uwb_core_mcu)
