# tests: filled in by its issue.
add_subdirectory(support)
add_subdirectory(replay)
add_subdirectory(plan)
add_subdirectory(protocol)
add_subdirectory(daemon)
add_subdirectory(deploy)
add_subdirectory(sim)
add_subdirectory(gateway)
add_subdirectory(api)
add_subdirectory(mqtt)   # issue 16: MQTT publisher against a real mosquitto
add_subdirectory(omlox)  # issue 16: omlox location output
add_subdirectory(web)
