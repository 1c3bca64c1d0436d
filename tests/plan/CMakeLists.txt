# tests/plan: end-to-end tests of `uwbctl plan` (the real binary run as a process).
uwb_add_test(NAME plan_cli_test
  SOURCES plan_cli_test.cpp ../replay/uwbctl_runner.cpp
  LIBS uwbd_store uwb_sim)
if(TARGET plan_cli_test)
  target_compile_definitions(plan_cli_test PRIVATE
    UWBCTL_PATH="$<TARGET_FILE:uwbctl>"
    UWB_SIM_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
  add_dependencies(plan_cli_test uwbctl)
endif()
