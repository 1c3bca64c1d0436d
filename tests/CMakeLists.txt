# tests: filled in by its issue.
add_subdirectory(replay)
add_subdirectory(protocol)
