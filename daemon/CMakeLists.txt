# daemon: filled in by its issue.
add_subdirectory(store)

# Process shell of uwbd (metrics, hub, http, app). Targets found GLOBAL so tests/ can link them too.
find_package(Boost 1.74 REQUIRED GLOBAL)            # header-only Asio and Beast
find_package(spdlog REQUIRED GLOBAL)
find_package(tomlplusplus REQUIRED GLOBAL)
find_package(CLI11 REQUIRED GLOBAL)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET GLOBAL libsystemd)
add_subdirectory(metrics)
add_subdirectory(hub)
add_subdirectory(http)
add_subdirectory(devices)
add_subdirectory(estimation)
add_subdirectory(scheduling)  # site RF model, anchor sets, slot plan, anchor planning (issue 12)
add_subdirectory(calibration) # antenna-delay and self-survey solvers (issue 13)
add_subdirectory(configpush)
add_subdirectory(ingest)
add_subdirectory(firmware) # firmware repository, release keys, chunk serving (issue 14)
add_subdirectory(core)    # the gateway core: event-driven parts (issue 10)
add_subdirectory(ota)     # firmware rollouts (issue 14)
add_subdirectory(app)
add_subdirectory(mqtt)    # MQTT publisher (issue 16)
add_subdirectory(omlox)   # omlox-compatible location output (issue 16)
add_subdirectory(api)   # public API (issue 5): gRPC, REST/JSON, WebSocket, tokens
