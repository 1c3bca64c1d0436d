# daemon/core: the gateway's logic as small single-threaded parts driven by events with an explicit
# time, over an injected clock, datagram transport and store executor (docs/architecture.md).
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(uwbd_gateway_core STATIC
  clock.cpp drop_counters.cpp history_batcher.cpp tag_rates.cpp tag_tracking.cpp device_registry.cpp config_publisher.cpp
  frame_intake.cpp control_queue.cpp tag_scheduler.cpp calibration_run.cpp calibration_record.cpp calibration_events.cpp
  tag_calibration.cpp tag_calibration_record.cpp board_settings_push.cpp gateway_core.cpp)
target_include_directories(uwbd_gateway_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_gateway_core
  PUBLIC uwb_calibration uwb_scheduling uwbd_firmware uwbd_ingest uwbd_devices uwbd_estimation uwbd_configpush uwbd_store uwbd_hub uwbd_metrics uwb_core uwb_proto_cpp
  PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json)
uwb_warnings(uwbd_gateway_core)

uwb_add_test(NAME uwbd_core_test SOURCES control_queue_test.cpp drop_counters_test.cpp tag_rates_test.cpp tag_tracking_test.cpp
  tag_scheduler_test.cpp calibration_run_test.cpp
  LIBS uwbd_gateway_core)
