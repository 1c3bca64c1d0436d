# daemon: filled in by its issue.
add_subdirectory(store)
