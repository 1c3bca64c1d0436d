# daemon/ota: firmware rollouts (issue 14): planning, the rollout engine (durable in the store), its
# glue to the store's fleet view; each board's latest OTA status (in memory, device_ota_table.h).
find_package(spdlog REQUIRED)

add_library(uwbd_ota STATIC rollout_plan.cpp rollout_engine.cpp rollout_feed.cpp store_fleet.cpp device_ota_table.cpp)
target_include_directories(uwbd_ota PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_ota PUBLIC uwbd_store uwb_proto_cpp uwb_core PRIVATE spdlog::spdlog)
uwb_warnings(uwbd_ota)

uwb_add_test(NAME uwbd_ota_test SOURCES rollout_plan_test.cpp rollout_engine_test.cpp rollout_durability_test.cpp
  LIBS uwbd_ota)
