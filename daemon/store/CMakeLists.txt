# uwbd_store: the gateway daemon's SQLite store (sites, survey + audit, devices, config revisions,
# settings, position history) and the survey CSV loader.
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(uwbd_store STATIC
  rollout_records.cpp
  schema.cpp
  site_layout.cpp
  sqlite_db.cpp
  store_anchors.cpp
  store_calibration_runs.cpp
  store_tag_calibrations.cpp
  store_config.cpp
  store_devices.cpp
  store_firmware.cpp
  store_open.cpp
  store_positions.cpp
  store_rollouts.cpp
  store_sites.cpp
  store_tokens.cpp
  survey_csv.cpp
  validation.cpp
)
target_include_directories(uwbd_store PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_store
  PUBLIC uwb_core uwb_scheduling
  PRIVATE SQLite::SQLite3 spdlog::spdlog nlohmann_json::nlohmann_json uwb_csv)
uwb_warnings(uwbd_store)

uwb_add_test(NAME uwbd_store_test
  SOURCES
    schema_test.cpp
    store_anchor_test.cpp
    store_calibration_run_test.cpp store_tag_calibration_test.cpp
    store_config_test.cpp
    store_device_test.cpp
    store_durability_test.cpp
    store_perf_test.cpp
    store_position_test.cpp
    store_site_test.cpp
    store_site_layout_test.cpp
    store_token_test.cpp
    survey_csv_test.cpp
  LIBS uwbd_store SQLite::SQLite3 nlohmann_json::nlohmann_json)
if(TARGET uwbd_store_test)
  # store_site_layout_test reads web/src/math/los-cases.json (shared with the dashboard's LOS test).
  target_compile_definitions(uwbd_store_test PRIVATE UWB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
