# uwb_replay: the replay engine (no CLI), reusable and testable on its own.
add_library(uwb_replay STATIC
  replay/accuracy.cpp
  replay/anchors_csv.cpp
  replay/filter_toml.cpp
  replay/positions_csv.cpp
  replay/replay.cpp
  replay/static_points.cpp
)
target_include_directories(uwb_replay PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_replay PUBLIC uwb_core uwb_window uwb_csv PRIVATE tomlplusplus::tomlplusplus)
uwb_warnings(uwb_replay)

uwb_add_test(NAME sdk_replay_test
  SOURCES replay/accuracy_test.cpp replay/anchors_csv_test.cpp replay/filter_toml_test.cpp
    replay/static_points_test.cpp
  LIBS uwb_replay)

# uwb_accuracy_report: the HTML/SVG + JSON accuracy report of `uwbctl accuracy --report`.
find_package(nlohmann_json 3 REQUIRED)
add_library(uwb_accuracy_report STATIC
  report/accuracy_report.cpp
  report/html_escape.cpp
  report/paper_reference.cpp
  report/svg_chart.cpp
)
target_include_directories(uwb_accuracy_report PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_accuracy_report PUBLIC uwb_replay PRIVATE nlohmann_json::nlohmann_json)
uwb_warnings(uwb_accuracy_report)

uwb_add_test(NAME sdk_accuracy_report_test
  SOURCES report/accuracy_report_test.cpp report/svg_chart_test.cpp
  LIBS uwb_accuracy_report nlohmann_json::nlohmann_json)

# uwb_plan: the inputs (from a uwbsim scenario) and outputs (survey CSV, SVG map) of `uwbctl plan`.
add_library(uwb_plan STATIC plan/plan_inputs.cpp plan/plan_output.cpp)
target_include_directories(uwb_plan PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_plan PUBLIC uwb_scheduling uwb_sim)
uwb_warnings(uwb_plan)

uwb_add_test(NAME sdk_plan_test SOURCES plan/plan_inputs_test.cpp plan/plan_output_test.cpp LIBS uwb_plan uwbd_store)
if(TARGET sdk_plan_test)
  target_compile_definitions(sdk_plan_test PRIVATE UWB_SIM_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
endif()

# uwb_provision: the serial console conversation of `uwbctl provision` (firmware/app/provisioning.h).
add_library(uwb_provision STATIC provision/serial_console.cpp provision/provision_flow.cpp)
target_include_directories(uwb_provision PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_provision PUBLIC uwb_core)
uwb_warnings(uwb_provision)
uwb_add_test(NAME sdk_provision_test SOURCES provision/provision_flow_test.cpp LIBS uwb_provision uwb_firmware_app)

# uwbctl: one file per subcommand.
add_executable(uwbctl main.cpp replay_command.cpp accuracy_command.cpp
  api_cli.cpp anchors_command.cpp devices_command.cpp positions_command.cpp config_command.cpp tokens_command.cpp
  calibrate_command.cpp rollout_command.cpp firmware_command.cpp plan_command.cpp provision_command.cpp)
target_link_libraries(uwbctl PRIVATE uwb_replay uwb_accuracy_report CLI11::CLI11 uwb_client uwb_board_id uwb_plan uwb_provision
  uwbd_store uwb_release_key_file)
uwb_warnings(uwbctl)
