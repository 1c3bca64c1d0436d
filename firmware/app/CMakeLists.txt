# firmware/app: the portable tag and anchor firmware (state machines, session, config store, codecs).
#
#   uwb_firmware_app  host build (links uwb_core, Scalar = double): simulator, uwbsim, tests
#   uwb_firmware_mcu  the same sources built like firmware: UWB_MCU_FLAGS (-fno-exceptions -fno-rtti,
#                     float Scalar), linking uwb_core_mcu and the nanopb structs. CI builds it.
set(UWB_FIRMWARE_APP_SOURCES
  twr_frames.cpp
  anchor_responder.cpp
  tag_ranging.cpp
  board_config.cpp
  config_assembly.cpp
  record_store.cpp
  device_identity.cpp
  gateway_session.cpp
  tdma.cpp
  tag_schedule.cpp
  board_settings.cpp
  tag_app.cpp
  anchor_calibration.cpp
  boot_control.cpp
  ota_agent.cpp
  board.cpp
  ble_config_codec.cpp
  provisioning.cpp
)

add_library(uwb_firmware_app STATIC ${UWB_FIRMWARE_APP_SOURCES})
target_include_directories(uwb_firmware_app PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_firmware_app PUBLIC uwb_core uwb_hal uwb_proto_nanopb)
uwb_warnings(uwb_firmware_app)

add_library(uwb_firmware_mcu STATIC ${UWB_FIRMWARE_APP_SOURCES})
target_include_directories(uwb_firmware_mcu PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_firmware_mcu PUBLIC uwb_core_mcu uwb_hal uwb_proto_nanopb)
target_compile_options(uwb_firmware_mcu PRIVATE ${UWB_MCU_FLAGS})
uwb_warnings(uwb_firmware_mcu)


uwb_add_test(NAME firmware_app_test
  SOURCES fake_radio_testutil.cpp twr_frames_test.cpp tag_ranging_test.cpp anchor_responder_test.cpp
          record_store_test.cpp board_test.cpp board_config_test.cpp config_assembly_test.cpp ble_config_codec_test.cpp provisioning_test.cpp
          tag_app_test.cpp tag_schedule_test.cpp ota_agent_test.cpp board_settings_test.cpp
  LIBS uwb_firmware_app)
