# tests/sim: the firmware end to end on the simulated site (uwbsim's library).
uwb_add_test(NAME sim_end_to_end_test
  SOURCES sim_end_to_end_test.cpp
  LIBS uwb_uwbsim uwb_replay
  TIMEOUT 600)
uwb_add_test(NAME sim_enrollment_test
  SOURCES sim_enrollment_test.cpp
  LIBS uwb_uwbsim)
uwb_add_test(NAME sim_dw3000_radio_test
  SOURCES sim_dw3000_radio_test.cpp
  LIBS uwb_uwbsim
  TIMEOUT 600)
uwb_add_test(NAME sim_tag_schedule_test
  SOURCES sim_tag_schedule_test.cpp
  LIBS uwb_uwbsim)
uwb_add_test(NAME sim_ota_test
  SOURCES sim_ota_test.cpp
  LIBS uwb_uwbsim)
uwb_add_test(NAME sim_board_platform_test
  SOURCES sim_board_platform_test.cpp
  LIBS uwb_uwbsim)
uwb_add_test(NAME sim_no_heap_test
  SOURCES sim_no_heap_test.cpp
  LIBS uwb_uwbsim
  TIMEOUT 600)
foreach(t sim_end_to_end_test sim_enrollment_test sim_ota_test sim_dw3000_radio_test sim_tag_schedule_test sim_board_platform_test sim_no_heap_test)
  if(TARGET ${t})
    target_compile_definitions(${t} PRIVATE
      UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
  endif()
endforeach()
if(TARGET sim_no_heap_test)
  # The test replaces the global operator new/delete with malloc/free on purpose.
  target_compile_options(sim_no_heap_test PRIVATE -Wno-mismatched-new-delete)
endif()
if(TARGET uwb_gateway_cosim)
  uwb_add_test(NAME sim_scheduling_test
    SOURCES sim_scheduling_test.cpp
    LIBS uwb_gateway_cosim
    TIMEOUT 600)
  uwb_add_test(NAME sim_calibration_test
    SOURCES sim_calibration_test.cpp
    LIBS uwb_gateway_cosim
    TIMEOUT 300)
  if(TARGET sim_calibration_test)
    target_compile_definitions(sim_calibration_test PRIVATE
      UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
  endif()
endif()
