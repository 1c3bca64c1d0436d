# bench: Google Benchmark programs (built when UWB_BUILD_BENCH is ON).
find_package(benchmark REQUIRED)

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

# gateway_bench: uwbd gateway core over loopback UDP (ingest rate, latency, memory per tag, start-up,
# and the bare recvmmsg + open + parse loop under the same traffic).
if(TARGET uwb_gateway_testutil)
  add_executable(gateway_bench gateway_bench.cpp bare_ingest_loop.cpp)
  target_link_libraries(gateway_bench PRIVATE uwbd_gateway uwb_gateway_testutil)
  uwb_warnings(gateway_bench)
endif()
