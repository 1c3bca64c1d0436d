# bench: Google Benchmark programs (built when UWB_BUILD_BENCH is ON).
find_package(benchmark REQUIRED)
find_package(spdlog REQUIRED)

# replay_bench: rows/s of parse + estimate + write of `uwbctl replay` on a synthetic log.
add_executable(replay_bench replay_bench.cpp)
target_link_libraries(replay_bench PRIVATE uwb_replay uwb_synth benchmark::benchmark)
uwb_warnings(replay_bench)

# store_bench: gateway store start-up (10 000 devices) and hot paths; see bench/store_bench.cpp.
add_executable(store_bench store_bench.cpp)
target_link_libraries(store_bench PRIVATE uwbd_store benchmark::benchmark)
uwb_warnings(store_bench)

# sim_bench: the firmware on the simulated channel: round time, TDMA capacity, offline speed-up.
add_executable(sim_bench sim_bench.cpp)
target_link_libraries(sim_bench PRIVATE uwb_uwbsim)
target_compile_definitions(sim_bench PRIVATE UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
uwb_warnings(sim_bench)

# plan_bench: wall time of the anchor planner (`uwbctl plan`) on warehouse.toml and hall.toml.
add_executable(plan_bench plan_bench.cpp)
target_link_libraries(plan_bench PRIVATE uwb_plan)
target_compile_definitions(plan_bench PRIVATE UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
uwb_warnings(plan_bench)

# gateway_bench: uwbd gateway core over loopback UDP (ingest rate, latency, memory per tag, start-up,
# and the bare recvmmsg + open + parse loop under the same traffic).
if(TARGET uwb_gateway_testutil)
  add_executable(gateway_bench gateway_bench.cpp bare_ingest_loop.cpp)
  target_link_libraries(gateway_bench PRIVATE uwbd_gateway uwb_gateway_testutil uwbd_mqtt)
  uwb_warnings(gateway_bench)
endif()

# accuracy_bench: every estimator (current TagTracker, the frozen pre-issue-11 tracker in
# bench/legacy/, per-epoch least squares, the window estimator once it exists) on every simulator
# scenario and several seeds; runs the built uwbsim as a subprocess. Prints a table, asserts nothing.
add_executable(accuracy_bench accuracy_bench.cpp accuracy_breakdown.cpp accuracy_estimators.cpp sim_runner.cpp
  legacy/tag_tracker.cpp)
target_include_directories(accuracy_bench PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(accuracy_bench PRIVATE uwb_replay uwb_accuracy_report uwb_window uwb_sim uwb_core uwb_csv CLI11::CLI11)
target_compile_definitions(accuracy_bench PRIVATE UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
add_dependencies(accuracy_bench uwbsim)
uwb_warnings(accuracy_bench)
uwb_add_test(NAME accuracy_bench_unit_test SOURCES sim_runner_test.cpp sim_runner.cpp LIBS uwb_core LABELS fast)
uwb_add_test(NAME accuracy_breakdown_test SOURCES accuracy_breakdown_test.cpp accuracy_breakdown.cpp
  LIBS uwb_replay uwb_core LABELS fast)
if(UWB_BUILD_TESTS)
  # Smoke run: one short scenario, one seed; the table header and rows must appear (< 20 s).
  add_test(NAME accuracy_bench_smoke
    COMMAND accuracy_bench --scenarios paper-room,no-such-scenario --seeds 1 --duration 10)
  set_tests_properties(accuracy_bench_smoke PROPERTIES LABELS "fast;bench" TIMEOUT 20
    PASS_REGULAR_EXPRESSION "scenario +seed +estim\\. +fixes.*paper-room +1 ekf +[1-9][0-9]* .*paper-room +1 legacy .*paper-room +1 ls .*paper-room +all ekf .*target paper-room ekf: LOS RMSE.*no-such-scenario skipped")
endif()

# scheduling_bench: per-tag anchor sets and the slot plan (issue 12) on a 100 x 60 m hall with 40
# anchors and 500 tags, and on the warehouse: Plan / Reassign time, updates/s, reuse, starved.
add_executable(scheduling_bench scheduling_bench.cpp)
target_link_libraries(scheduling_bench PRIVATE uwb_scheduling)
uwb_warnings(scheduling_bench)
# site_scheduling_bench: per-tag scheduling (issue 12) on simulated sites, the firmware and the gateway
# core in lockstep on simulated time (tests/support/gateway_cosim.h). See bench/README.md.
if(TARGET uwb_gateway_cosim)
  add_executable(site_scheduling_bench site_scheduling_bench.cpp)
  target_link_libraries(site_scheduling_bench PRIVATE uwb_gateway_cosim CLI11::CLI11 spdlog::spdlog)
  target_compile_definitions(site_scheduling_bench PRIVATE UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
  uwb_warnings(site_scheduling_bench)
  # calibration_run_bench: the whole calibration run (issue 13), firmware + gateway core in lockstep.
  add_executable(calibration_run_bench calibration_run_bench.cpp)
  target_link_libraries(calibration_run_bench PRIVATE uwb_gateway_cosim spdlog::spdlog)
  target_compile_definitions(calibration_run_bench PRIVATE UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
  uwb_warnings(calibration_run_bench)
endif()

# calibration_bench: antenna-delay calibration and self-survey (issue 13) on the anchors of
# paper-room.toml and warehouse.toml, 3 seeds: delay error, range bias, position error, solve time.
add_executable(calibration_bench calibration_bench.cpp)
target_link_libraries(calibration_bench PRIVATE uwb_calibration_synth uwb_sim)
target_compile_definitions(calibration_bench PRIVATE UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
uwb_warnings(calibration_bench)

# tdoa_bench: core/tdoa clock sync + TDoA solver on the anchors of hall.toml and paper-room.toml with
# the simulator's clock and propagation models, 3 seeds: sync residual, position RMSE/p95, solve time.
add_executable(tdoa_bench tdoa_bench.cpp)
target_link_libraries(tdoa_bench PRIVATE uwb_sim uwb_core)
target_compile_definitions(tdoa_bench PRIVATE UWB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/firmware/sim/scenarios")
uwb_warnings(tdoa_bench)
if(UWB_BUILD_TESTS)
  # Smoke run (< 1 s): both layouts, all three seeds, every row printed.
  add_test(NAME tdoa_bench_smoke COMMAND tdoa_bench --tags 200)
  set_tests_properties(tdoa_bench_smoke PROPERTIES LABELS "fast;bench" TIMEOUT 20
    PASS_REGULAR_EXPRESSION "blink 12 B PSDU.*hall: 40 anchors.*seed 3 +sync residual interp.*2-D fixed height +RMSE.*paper-room: 5 anchors.*seed 3 .*3-D z in")
endif()

# mqtt_bench: the MQTT publisher at the full position rate against a real mosquitto (issue 16):
# keeps up or drops and counts; hub Publish() throughput with MQTT on vs off; Publish -> on_message
# latency at half load. Needs /usr/sbin/mosquitto at run time.
if(TARGET uwbd_mqtt)
  add_executable(mqtt_bench mqtt_bench.cpp)
  target_link_libraries(mqtt_bench PRIVATE uwbd_mqtt)
  uwb_warnings(mqtt_bench)
endif()

# ota_rollout_bench.py (issue 14): a firmware rollout over real uwbd + uwbsim + uwbctl processes in
# real time (a script; see bench/README.md). Smoke run: 6 boards, 64 KiB, no loss; the rollout must
# complete with no board bricked. The rate tolerance is wide (0.5): on a loaded 2-core CI machine a
# 2 s download window is too short to hold tag rates to 5 %; the full run checks that.
if(UWB_BUILD_TESTS AND TARGET uwbd AND TARGET uwbsim AND TARGET uwbctl)
  find_package(Python3 COMPONENTS Interpreter)
  if(Python3_Interpreter_FOUND)
    add_test(NAME ota_rollout_bench_smoke
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ota_rollout_bench.py --bin $<TARGET_FILE_DIR:uwbd>
              --boards 6 --anchors 4 --image-kib 64 --loss 0 --settle-s 1 --baseline-s 5 --rate-tolerance 0.5
              --timeout-s 60 --enrol-timeout-s 30)
    set_tests_properties(ota_rollout_bench_smoke PROPERTIES LABELS "bench" TIMEOUT 120
      PASS_REGULAR_EXPRESSION "rollout +COMPLETED.*boards bricked +0.*result: PASS")
  endif()
endif()
