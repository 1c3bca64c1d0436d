# uwbsim: the simulated site (firmware boards on the sim platform), its offline and real-time
# drivers (library uwb_uwbsim, used by tests/sim and bench/sim_bench) and the executable.
find_package(CLI11 CONFIG REQUIRED)

add_library(uwb_uwbsim STATIC
  sim_site.cpp
  offline_run.cpp
  realtime_run.cpp
  pty_console.cpp
)
target_include_directories(uwb_uwbsim PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_uwbsim PUBLIC uwb_sim uwb_dw3000_model uwb_firmware_app uwb_replay uwb_csv)
uwb_warnings(uwb_uwbsim)

add_executable(uwbsim main.cpp)
target_link_libraries(uwbsim PRIVATE uwb_uwbsim CLI11::CLI11)
uwb_warnings(uwbsim)

uwb_add_test(NAME uwbsim_offline_run_test
  SOURCES offline_run_test.cpp
  LIBS uwb_uwbsim uwb_replay)
if(TARGET uwbsim_offline_run_test)
  target_compile_definitions(uwbsim_offline_run_test PRIVATE
    UWB_SIM_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
endif()
