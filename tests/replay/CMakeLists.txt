# tests/replay: end-to-end tests of `uwbctl replay` (the real binary run as a process).
uwb_add_test(NAME replay_cli_test
  SOURCES replay_cli_test.cpp uwbctl_runner.cpp
  LIBS uwb_csv uwb_synth)
if(TARGET replay_cli_test)
  target_compile_definitions(replay_cli_test PRIVATE
    UWBCTL_PATH="$<TARGET_FILE:uwbctl>"
    UWB_SAMPLE_DIR="${CMAKE_SOURCE_DIR}/data/samples/paper-room"
    UWB_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden")
  add_dependencies(replay_cli_test uwbctl)
endif()
