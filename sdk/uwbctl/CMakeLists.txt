# uwb_replay: the replay engine (no CLI), reusable and testable on its own.
add_library(uwb_replay STATIC
  replay/accuracy.cpp
  replay/anchors_csv.cpp
  replay/filter_toml.cpp
  replay/positions_csv.cpp
  replay/replay.cpp
)
target_include_directories(uwb_replay PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_replay PUBLIC uwb_core uwb_window uwb_csv PRIVATE tomlplusplus::tomlplusplus)
uwb_warnings(uwb_replay)

uwb_add_test(NAME sdk_replay_test
  SOURCES replay/accuracy_test.cpp replay/anchors_csv_test.cpp replay/filter_toml_test.cpp
  LIBS uwb_replay)

# uwbctl: one file per subcommand.
add_executable(uwbctl main.cpp replay_command.cpp accuracy_command.cpp
  api_cli.cpp anchors_command.cpp devices_command.cpp positions_command.cpp config_command.cpp tokens_command.cpp)
target_link_libraries(uwbctl PRIVATE uwb_replay CLI11::CLI11 uwb_client uwb_board_id)
uwb_warnings(uwbctl)
