# tests/api: the public API (issue 5) against a real uwbd over loopback: REST/JSON + WebSocket,
# gRPC through the C++ SDK, HTTPS/wss/gRPC TLS, live streams from uwbsim boards, uwbctl's
# subcommands, and the installed uwb_client CMake package.
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED)

uwb_add_test(NAME api_rest_test SOURCES api_rest_test.cpp
  LIBS nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 300)
uwb_add_test(NAME api_grpc_test SOURCES api_grpc_test.cpp
  LIBS uwb_client nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 300)
# HTTPS / wss / gRPC TLS with a self-signed certificate made by the openssl CLI at run time.
uwb_add_test(NAME api_tls_test SOURCES api_tls_test.cpp
  LIBS uwb_client nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 300)
# Issue 9: the outside probe's attacks (query overrides, bad UTF-8, WebSocket leaks, slow clients).
uwb_add_test(NAME api_robustness_test SOURCES api_robustness_test.cpp
  LIBS nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 300)
# Issue 14: firmware keygen/sign (uwbctl), streamed REST upload and gRPC upload to a real uwbd.
uwb_add_test(NAME api_firmware_test SOURCES api_firmware_test.cpp
  LIBS nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 120)
foreach(t api_rest_test api_grpc_test api_tls_test api_robustness_test api_firmware_test)
  if(TARGET ${t})
    target_compile_definitions(${t} PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>" UWBCTL_BINARY="$<TARGET_FILE:uwbctl>")
    add_dependencies(${t} uwbd uwbctl)
  endif()
endforeach()

# Live streams with uwbsim boards in real time.
if(TARGET uwbsim)
  uwb_add_test(NAME api_live_test SOURCES api_live_test.cpp
    LIBS uwb_client nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 600)
  if(TARGET api_live_test)
    target_compile_definitions(api_live_test PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>"
      UWBSIM_BINARY="$<TARGET_FILE:uwbsim>" UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
    add_dependencies(api_live_test uwbd uwbsim)
  endif()
  uwb_add_test(NAME api_calibration_live_test SOURCES api_calibration_live_test.cpp
    LIBS nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 300)
  if(TARGET api_calibration_live_test)
    target_compile_definitions(api_calibration_live_test PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>"
      UWBSIM_BINARY="$<TARGET_FILE:uwbsim>" UWBCTL_BINARY="$<TARGET_FILE:uwbctl>"
      UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
    add_dependencies(api_calibration_live_test uwbd uwbsim uwbctl)
  endif()
  uwb_add_test(NAME api_tag_calibration_live_test SOURCES api_tag_calibration_live_test.cpp
    LIBS nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 120)
  if(TARGET api_tag_calibration_live_test)
    target_compile_definitions(api_tag_calibration_live_test PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>"
      UWBSIM_BINARY="$<TARGET_FILE:uwbsim>" UWBCTL_BINARY="$<TARGET_FILE:uwbctl>"
      UWB_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    add_dependencies(api_tag_calibration_live_test uwbd uwbsim uwbctl)
  endif()
endif()

# find_package(uwb_client) from an install tree: install the component, configure and build a tiny
# consumer project against it, run it.
if(UWB_BUILD_TESTS)
  add_test(NAME api_sdk_install_test
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DCONSUMER_SRC=${CMAKE_CURRENT_SOURCE_DIR}/sdk_consumer
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/sdk_install_test -P ${CMAKE_CURRENT_SOURCE_DIR}/sdk_install_test.cmake)
  set_tests_properties(api_sdk_install_test PROPERTIES TIMEOUT 900 LABELS sdk)
endif()

# The Python SDK (sdk/python) against a real uwbd.
find_program(UWB_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(UWB_BUILD_TESTS AND UWB_SYSTEM_PYTHON3 AND TARGET uwb_client_python)
  add_test(NAME api_python_sdk_test COMMAND ${UWB_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python_sdk_test.py -v)
  set_tests_properties(api_python_sdk_test PROPERTIES TIMEOUT 120 LABELS "process;sdk"
    ENVIRONMENT "PYTHONPATH=${UWB_PYTHON_SDK_DIR};UWBD_BINARY=$<TARGET_FILE:uwbd>;UWBSIM_BINARY=$<TARGET_FILE:uwbsim>;UWB_SCENARIO=${CMAKE_SOURCE_DIR}/firmware/sim/scenarios/paper-room.toml")
endif()
