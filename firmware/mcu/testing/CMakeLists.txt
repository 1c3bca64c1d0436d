# firmware/mcu/testing: the images run under qemu (firmware/mcu/CMakeLists.txt registers them).
set(_core ${UWB_ROOT}/core)

# The project's own core unit tests, unchanged, against gtest/gtest.h here (the GoogleTest subset).
# Chosen: every test file of core/ranging, core/estimation and core/time that needs no heap.
# Left out (they use std::vector/std::string or the synthetic scenario generator, which allocate):
# filter_settings_test, tag_tracker_*_test, multilateration_test, site_bounds_test; core/tdoa's tests
# use <random>'s long double maths, which picolibc and libstdc++ both define (a link clash): the
# float build on the host runs them (core_tdoa_mcu_test) and the image build compiles core/tdoa.
set(UWB_MCU_CORE_TEST_SOURCES
  ${_core}/ranging/twr_test.cpp ${_core}/ranging/range_bias_test.cpp ${_core}/ranging/rx_power_test.cpp
  ${_core}/estimation/anchor_table_test.cpp ${_core}/estimation/cv_ekf_test.cpp
  ${_core}/estimation/epoch_quality_test.cpp ${_core}/estimation/motion_model_test.cpp
  ${_core}/estimation/nlos_test.cpp ${_core}/estimation/range_gate_test.cpp
  ${_core}/estimation/range_model_test.cpp
  ${_core}/time/device_time_test.cpp)
# HEAP_TRAP: cv_ekf_test checks with Eigen's SelfAdjointEigenSolver, which keeps a heap branch (see
# mcu_tag_exchange below); a call would end the run.
uwb_mcu_image(mcu_core_tests HEAP_TRAP
  SOURCES gtest_runner.cpp core_tests_excluded.cpp ${UWB_MCU_CORE_TEST_SOURCES}
  LIBS ${UWB_MCU_CORE_LIBS})
target_include_directories(mcu_core_tests BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# The tag role (TagApp: TagRanging + EKF) against four scripted AnchorResponders over an in-memory
# radio; also the size report's image. HEAP_TRAP: core's TagTracker reaches Eigen's aligned_malloc
# (SelfAdjointEigenSolver in core/estimation/track_filter.h keeps a heap branch for temporaries
# above EIGEN_STACK_ALLOCATION_LIMIT), so the image cannot be linked without the entry points; the
# trap ends the run if one is ever called (docs/mcu.md, "Heap").
uwb_mcu_image(mcu_tag_exchange HEAP_TRAP
  SOURCES tag_exchange_main.cpp loopback_air.cpp ${UWB_ROOT}/firmware/sim/airtime.cpp
  LIBS uwb_mcu_app_tag)
