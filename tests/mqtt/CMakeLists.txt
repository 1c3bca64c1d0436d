# tests/mqtt: the MQTT publisher of a real uwbd (uwbsim boards in real time) against a real mosquitto
# the test starts on free ports (issue 16). Needs /usr/sbin/mosquitto, mosquitto_sub, mosquitto_passwd
# and openssl (deploy/install-deps.sh installs them). About 60-90 s on 2 cores.
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED)
if(TARGET uwbsim)
  uwb_add_test(NAME mqtt_process_test SOURCES mqtt_process_test.cpp
    LIBS nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL Threads::Threads LABELS process TIMEOUT 600)
  if(TARGET mqtt_process_test)
    target_compile_definitions(mqtt_process_test PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>"
      UWBSIM_BINARY="$<TARGET_FILE:uwbsim>" UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
    add_dependencies(mqtt_process_test uwbd uwbsim)
  endif()
endif()

# Issues 14, 16: the publisher's OTA device status throttle against a real mosquitto, in process
# (about 4 s). The helpers (mqtt_test_util.h) name the uwbd/uwbsim binaries; this test runs neither.
if(TARGET uwbsim)
  uwb_add_test(NAME mqtt_device_ota_test SOURCES mqtt_device_ota_test.cpp
    LIBS uwbd_mqtt nlohmann_json::nlohmann_json Boost::headers Threads::Threads LABELS process TIMEOUT 60)
  if(TARGET mqtt_device_ota_test)
    target_compile_definitions(mqtt_device_ota_test PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>"
      UWBSIM_BINARY="$<TARGET_FILE:uwbsim>" UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
  endif()
endif()
