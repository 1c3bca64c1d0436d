# fuzz/: libFuzzer targets, one per decoder of untrusted input (docs/fuzzing.md).
#
# Built by the `fuzz` preset (clang, -fsanitize=fuzzer-no-link,address,undefined for every library;
# -fsanitize=fuzzer links the targets). `cmake --build --preset fuzz` builds only the target
# `fuzz_targets` (these executables and the libraries they link), not the daemon or the tests.
# Seed corpora: fuzz/corpus/<target>/; dictionaries: fuzz/dict/<target>.dict. deploy/run-fuzz.sh runs
# them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "UWB_BUILD_FUZZ needs clang (libFuzzer); this build uses ${CMAKE_CXX_COMPILER_ID}. "
                      "Use the fuzz preset: cmake --preset fuzz")
endif()

add_custom_target(fuzz_targets)
set(UWB_FUZZ_TARGETS "" CACHE INTERNAL "The fuzz executables")
set(_fuzz_targets "")

# uwb_fuzz_target(name source.cpp LIBS lib ...): executable fuzz_<name> in <build>/bin.
function(uwb_fuzz_target name source)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${F_LIBS})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  uwb_warnings(fuzz_${name})
  add_dependencies(fuzz_targets fuzz_${name})
endfunction()

uwb_fuzz_target(frame_open frame_open_fuzz.cpp LIBS uwb_core)
uwb_fuzz_target(uplink uplink_fuzz.cpp LIBS uwb_core uwb_proto_cpp uwbd_estimation)
uwb_fuzz_target(config_push config_push_fuzz.cpp LIBS uwb_firmware_app)
uwb_fuzz_target(ble_config ble_config_fuzz.cpp LIBS uwb_firmware_app)
uwb_fuzz_target(rest_binding rest_binding_fuzz.cpp LIBS uwbd_api_core)
uwb_fuzz_target(survey_csv survey_csv_fuzz.cpp LIBS uwbd_store)
uwb_fuzz_target(range_log_csv range_log_csv_fuzz.cpp LIBS uwb_replay uwb_csv)
uwb_fuzz_target(scenario_toml scenario_toml_fuzz.cpp LIBS uwb_sim)
uwb_fuzz_target(static_files static_files_fuzz.cpp LIBS uwbd_http)
