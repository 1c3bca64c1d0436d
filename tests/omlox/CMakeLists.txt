# tests/omlox: uwbd's omlox location output (REST /v2/providers/..., WebSocket /v2/ws/socket) against
# real uwbd + uwbsim processes, with a client written from the omlox hub spec (issue 16). About 10 s.
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED)
if(TARGET uwbsim)
  uwb_add_test(NAME omlox_process_test SOURCES omlox_process_test.cpp
    LIBS nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 300)
  if(TARGET omlox_process_test)
    target_compile_definitions(omlox_process_test PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>"
      UWBSIM_BINARY="$<TARGET_FILE:uwbsim>" UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
    add_dependencies(omlox_process_test uwbd uwbsim)
  endif()
endif()
