# tests/daemon: process-level tests of the real uwbd binary.
find_package(SQLite3 REQUIRED)
uwb_add_test(NAME uwbd_process_test SOURCES uwbd_process_test.cpp LIBS uwbd_http SQLite::SQLite3 LABELS process)
if(TARGET uwbd_process_test)
  target_compile_definitions(uwbd_process_test PRIVATE UWBD_BINARY="$<TARGET_FILE:uwbd>")
  add_dependencies(uwbd_process_test uwbd)
endif()
