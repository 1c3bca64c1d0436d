# tests/api: the public API (issue 5) against a real uwbd over loopback: REST/JSON + WebSocket,
# gRPC through the C++ SDK, uwbctl's subcommands, and the installed uwb_client CMake package.
find_package(nlohmann_json 3 REQUIRED)

uwb_add_test(NAME api_rest_test SOURCES api_rest_test.cpp
  LIBS nlohmann_json::nlohmann_json Boost::headers Threads::Threads LABELS process TIMEOUT 300)
uwb_add_test(NAME api_grpc_test SOURCES api_grpc_test.cpp
  LIBS uwb_client nlohmann_json::nlohmann_json Boost::headers Threads::Threads LABELS process TIMEOUT 300)
foreach(t api_rest_test api_grpc_test)
  if(TARGET ${t})
    target_compile_definitions(${t} PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>" UWBCTL_BINARY="$<TARGET_FILE:uwbctl>")
    add_dependencies(${t} uwbd uwbctl)
  endif()
endforeach()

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
    ENVIRONMENT "PYTHONPATH=${UWB_PYTHON_SDK_DIR};UWBD_BINARY=$<TARGET_FILE:uwbd>")
endif()
