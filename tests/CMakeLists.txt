# tests: filled in by its issue.
add_subdirectory(replay)
add_subdirectory(protocol)
add_subdirectory(daemon)
add_subdirectory(deploy)
add_subdirectory(sim)
add_subdirectory(gateway)
add_subdirectory(api)
add_subdirectory(web)
