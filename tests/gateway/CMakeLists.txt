# tests/gateway: uwbd integration tests with real processes (uwbd, uwbsim) over loopback UDP, an
# in-process stall test, and the TestBoard sender they and bench/gateway_bench share.
find_package(nlohmann_json 3 REQUIRED)
find_package(SQLite3 REQUIRED)

add_library(uwb_gateway_testutil STATIC test_board.cpp)
target_include_directories(uwb_gateway_testutil PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_gateway_testutil PUBLIC uwb_core uwb_proto_cpp)
uwb_warnings(uwb_gateway_testutil)

uwb_add_test(NAME gateway_core_test SOURCES gateway_core_test.cpp LIBS uwbd_gateway_core uwb_gateway_testutil)
# Multi-part ConfigPush: 30 anchors in 2 parts, a lost part resent until the ack (fake clock, 1.2 s).
uwb_add_test(NAME gateway_config_parts_test SOURCES gateway_config_parts_test.cpp
             LIBS uwbd_gateway_core uwb_gateway_testutil uwb_firmware_app)
# Issue 13: calibration runs kept across a restart (fake clock, real SQLite; well under 1 s).
uwb_add_test(NAME gateway_calibration_restart_test SOURCES gateway_calibration_restart_test.cpp
             LIBS uwbd_gateway_core uwb_gateway_testutil)
# Issue 14: chunk serving through the core, real repository and SQLite, fake clock (about 1 s).
uwb_add_test(NAME gateway_ota_test SOURCES gateway_ota_test.cpp LIBS uwbd_gateway_core uwbd_firmware uwb_gateway_testutil)
uwb_add_test(NAME gateway_stall_test SOURCES gateway_stall_test.cpp LIBS uwbd_gateway uwb_gateway_testutil
             LABELS integration)
uwb_add_test(NAME gateway_security_test SOURCES gateway_security_test.cpp LIBS uwbd_gateway uwb_gateway_testutil
             SQLite::SQLite3 LABELS integration)
uwb_add_test(NAME gateway_history_test SOURCES gateway_history_test.cpp LIBS uwbd_gateway uwb_gateway_testutil
             LABELS integration)

if(TARGET uwb_uwbsim)
  uwb_add_test(NAME gateway_command_test SOURCES gateway_command_test.cpp
               LIBS uwbd_gateway uwb_gateway_testutil uwb_uwbsim LABELS integration TIMEOUT 120)
  if(TARGET gateway_command_test)
    target_compile_definitions(gateway_command_test PRIVATE UWB_GATEWAY_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endif()
endif()

if(TARGET uwbd AND TARGET uwbsim)
  uwb_add_test(NAME gateway_integration_test SOURCES gateway_integration_test.cpp
               LIBS uwb_gateway_testutil uwbd_http nlohmann_json::nlohmann_json LABELS integration TIMEOUT 600)
  if(TARGET gateway_integration_test)
    add_dependencies(gateway_integration_test uwbd uwbsim)
    target_compile_definitions(gateway_integration_test PRIVATE
      UWBD_BIN="$<TARGET_FILE:uwbd>" UWBSIM_BIN="$<TARGET_FILE:uwbsim>"
      UWB_GATEWAY_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endif()
endif()

# Provisioning of a factory-new uwbsim board over its pty by the real uwbctl, then enrolment in a
# real uwbd (about 1.5 s).
if(TARGET uwbd AND TARGET uwbsim AND TARGET uwbctl)
  uwb_add_test(NAME provision_e2e_test SOURCES provision_e2e_test.cpp
               LIBS uwb_provision uwbd_http nlohmann_json::nlohmann_json LABELS integration TIMEOUT 60)
  if(TARGET provision_e2e_test)
    add_dependencies(provision_e2e_test uwbd uwbsim uwbctl)
    target_compile_definitions(provision_e2e_test PRIVATE
      UWBD_BIN="$<TARGET_FILE:uwbd>" UWBSIM_BIN="$<TARGET_FILE:uwbsim>" UWBCTL_BIN="$<TARGET_FILE:uwbctl>"
      UWB_GATEWAY_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endif()
endif()

# Issue 14: a firmware rollout end to end: real uwbd + uwbsim site (ota_site.h) + uwbctl keygen/sign,
# REST upload and rollout; every board updated, a failing health check that halts, uwbd killed -9
# mid-download and mid-trial (ota_rollout_restart_test.cpp). Each case < 30 s.
if(TARGET uwbd AND TARGET uwbsim AND TARGET uwbctl)
  uwb_add_test(NAME ota_rollout_e2e_test SOURCES ota_rollout_e2e_test.cpp ota_rollout_restart_test.cpp ota_rollout_control_test.cpp
               LIBS uwbd_http nlohmann_json::nlohmann_json LABELS integration TIMEOUT 150)
  if(TARGET ota_rollout_e2e_test)
    add_dependencies(ota_rollout_e2e_test uwbd uwbsim uwbctl)
    target_compile_definitions(ota_rollout_e2e_test PRIVATE
      UWBD_BIN="$<TARGET_FILE:uwbd>" UWBSIM_BIN="$<TARGET_FILE:uwbsim>" UWBCTL_BIN="$<TARGET_FILE:uwbctl>"
      UWB_GATEWAY_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endif()
endif()

# Issues 14, 16: each board's OtaStatus through an in-process Gateway (real UDP, SQLite, firmware
# repository) and uwbd's ApiComponent: Device.ota over REST (about 1 s).
uwb_add_test(NAME gateway_device_ota_test SOURCES gateway_device_ota_test.cpp
             LIBS uwbd_gateway uwbd_api uwb_gateway_testutil nlohmann_json::nlohmann_json LABELS integration)
